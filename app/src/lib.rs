//! The library side of the `dynamac` binary: glue that tests and tools outside the binary need
//! too (a trained policy as a DynaBench agent).

pub mod agent;
