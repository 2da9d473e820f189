//! `dynamac inspect MODEL`.

use std::path::PathBuf;

use anyhow::Result;
use dynamac_trainer::Model;
use dynamac_workflows::describe;

/// Arguments of `inspect`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (*.dynamac.json).
    pub model: PathBuf,
}

/// Runs `inspect`.
pub fn run(a: Args) -> Result<()> {
    let m = Model::load(&a.model)?;
    print!("{}", describe::describe(&m));
    println!("valid: {}", a.model.display());
    Ok(())
}
