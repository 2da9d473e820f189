//! `dynamac inspect MODEL`.

use std::path::PathBuf;

use anyhow::Result;
use dynamac_trainer::Model;

/// Arguments of `inspect`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (*.dynamac.json).
    pub model: PathBuf,
}

/// A readable description of a model: arms, skills, frames with ω and link flags.
pub fn describe(m: &Model) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} v{} · task {} · method {} · {} Hz · {}",
        m.format,
        m.version,
        m.task,
        m.config.method.as_str(),
        m.config.rate_hz,
        m.created_by
    );
    for arm in &m.arms {
        let _ = writeln!(s, "arm {}: {} skills", arm.name, arm.skills.len());
        for (k, sk) in arm.skills.iter().enumerate() {
            let sel: Vec<String> = sk
                .frames
                .iter()
                .filter(|f| f.selected)
                .map(|f| format!("{} (ω {:.2})", f.name, f.omega))
                .collect();
            let linked: Vec<&str> = sk
                .frames
                .iter()
                .filter(|f| f.linked)
                .map(|f| f.name.as_str())
                .collect();
            let _ = writeln!(
                s,
                "  skill {k}: {} steps ({:.2} s) · models {} · selected {} · linked [{}]",
                sk.n_steps,
                sk.n_steps as f64 / m.config.rate_hz,
                sk.hand.describe(),
                sel.join(", "),
                linked.join(", ")
            );
        }
    }
    s
}

/// Runs `inspect`.
pub fn run(a: Args) -> Result<()> {
    let m = Model::load(&a.model)?;
    print!("{}", describe(&m));
    println!("valid: {}", a.model.display());
    Ok(())
}
