//! The `vkskin` command line. Each subcommand lives in `src/cli/<name>.rs`.

mod cli;

use clap::Parser;

fn main() {
    let args = cli::Cli::parse();
    if let Err(e) = cli::run(args) {
        eprintln!("vkskin: {e}");
        std::process::exit(2);
    }
}
