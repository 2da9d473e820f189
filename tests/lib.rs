//! End-to-end tests live in `tests/tests/`; this holds what several of them share.

use std::path::PathBuf;
use std::process::{Command, Stdio};

/// The `dynamac` binary beside the test (or `$DYNAMAC_BIN`), checked to have `verb` (which
/// needs cargo feature `feature`); the assertion says how to build it.
pub fn dynamac_bin(verb: &str, feature: &str) -> PathBuf {
    let p = match std::env::var_os("DYNAMAC_BIN") {
        Some(p) => PathBuf::from(p),
        None => {
            let exe = std::env::current_exe().expect("the test's own path");
            let deps = exe.parent().expect("target/<profile>/deps");
            deps.parent().expect("target/<profile>").join("dynamac")
        }
    };
    let ok = Command::new(&p)
        .args([verb, "--help"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        ok,
        "no dynamac binary with `{verb}` at {}: build it with `cargo build -p dynamac --features {feature}` \
         (or run `cargo test --workspace --all-features`), or point DYNAMAC_BIN at one",
        p.display()
    );
    p
}
