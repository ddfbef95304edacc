//! The `vkskin` command line. Each subcommand lives in `src/cli/<name>.rs`.

mod cli;

use clap::Parser;

fn main() {
    // Like other Unix tools, end quietly when the reader of our output goes away
    // (`vkskin pose walk.bvh | head`): Rust ignores SIGPIPE, which turns it into a panic in
    // `println!`.
    #[cfg(unix)]
    // SAFETY: restoring the default action of a signal, before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args = cli::Cli::parse();
    if let Err(e) = cli::run(args) {
        eprintln!("vkskin: {e}");
        std::process::exit(2);
    }
}
