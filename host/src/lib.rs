//! Strider's host toolchain: robots, simulator, optimizer, transports, emulator and the CLI.

pub mod bench;
pub mod cli;
pub mod demo;
pub mod design;
pub mod emulate;
pub mod gait;
pub mod optimize;
pub mod robots;
pub mod sim;
pub mod verify;
pub mod transport;
