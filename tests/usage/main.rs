//! What a user reads and types: the binary's commands, outputs and errors, and the
//! documentation that must match the code. One test binary; each other file of this
//! folder is a module (`cargo test --test usage cli::` runs one).

mod cli;
mod commands;
mod docs_campaigns;
mod docs_tables;
mod docs_usage;
