//! One module per CLI verb, plus what they share.

pub mod bench;
pub mod data;
pub mod demo;
pub mod evaluate;
pub mod inspect;
pub mod record;
pub mod train;
