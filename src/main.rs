//! The `vkskin` command line. Each subcommand lives in `src/cli/<name>.rs`.

mod cli;

use std::sync::atomic::{AtomicUsize, Ordering};

use clap::Parser;

/// Prints `log` records to stderr: vkskin's own notes at INFO (such as which device was
/// chosen, or that facet normals come from derivatives on a device without geometry shaders),
/// everything else (the validation layer, gpu-allocator's leak report) at WARN and above.
/// `VKSKIN_LOG=warn` quiets vkskin's notes; `VKSKIN_LOG=info` shows everyone's.
struct StderrLogger {
    warnings: AtomicUsize,
    everyone_at_info: bool,
    own_at_info: bool,
}

impl log::Log for StderrLogger {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Warn
            || self.everyone_at_info
            || (self.own_at_info && m.target().starts_with("vkskin"))
    }

    fn log(&self, record: &log::Record) {
        if !self.enabled(record.metadata()) {
            return;
        }
        if record.level() <= log::Level::Warn {
            self.warnings.fetch_add(1, Ordering::SeqCst);
        }
        let level = record.level().to_string().to_ascii_lowercase();
        eprintln!("vkskin: {level}: {}", record.args());
    }

    fn flush(&self) {}
}

fn main() {
    // Like other Unix tools, end quietly when the reader of our output goes away
    // (`vkskin pose walk.bvh | head`): Rust ignores SIGPIPE, which turns it into a panic in
    // `println!`.
    #[cfg(unix)]
    // SAFETY: restoring the default action of a signal, before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    vkskin::output::install_signal_cleanup(); // Ctrl-C removes half-written outputs
    let level = std::env::var("VKSKIN_LOG").unwrap_or_default();
    let logger: &'static StderrLogger = Box::leak(Box::new(StderrLogger {
        warnings: AtomicUsize::new(0),
        everyone_at_info: level == "info",
        own_at_info: level != "warn",
    }));
    if log::set_logger(logger).is_ok() {
        log::set_max_level(log::LevelFilter::Info);
    }

    let args = cli::Cli::parse();
    if let Err(e) = cli::run(args) {
        eprintln!("vkskin: {e}");
        std::process::exit(2);
    }
    // Under validation (as the tests run it), a warning anywhere — a leaked allocation reported
    // at teardown among them — is a failure.
    let warnings = logger.warnings.load(Ordering::SeqCst);
    if warnings > 0 && std::env::var("VKSKIN_VALIDATION").as_deref() == Ok("1") {
        eprintln!(
            "vkskin: {warnings} warning(s) were logged under VKSKIN_VALIDATION=1 (see above)"
        );
        std::process::exit(3);
    }
}
