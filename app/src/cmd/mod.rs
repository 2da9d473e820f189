//! One module per CLI verb: flags → a `dynamac-workflows` call → print.

pub mod bench;
pub mod demo;
#[cfg(feature = "ros2")]
pub mod deploy;
pub mod evaluate;
#[cfg(feature = "lerobot")]
pub mod export;
pub mod inspect;
#[cfg(feature = "ros2")]
pub mod keys;
#[cfg(feature = "ros2")]
pub mod live;
pub mod record;
pub mod review;
#[cfg(feature = "gui")]
pub mod studio;
#[cfg(feature = "ros2")]
pub mod teleop;
pub mod train;

/// `--base` values: `midigap` or `tapas-gmm` (with TAPAS-GMM's default settings; a
/// configuration file sets the others).
pub fn parse_base(s: &str) -> Result<dynamac_trainer::stream::BaseConfig, String> {
    dynamac_trainer::stream::BaseConfig::parse(s)
        .ok_or_else(|| format!("unknown base policy `{s}`: use midigap or tapas-gmm"))
}
