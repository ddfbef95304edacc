//! The `vkskin` command line. Each subcommand lives in `src/cli/<name>.rs`.

mod cli;

use std::sync::atomic::{AtomicUsize, Ordering};

use clap::error::{ContextKind, ContextValue, ErrorKind};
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

    let args = match cli::Cli::try_parse() {
        Ok(args) => args,
        Err(e) => usage_error(e),
    };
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

/// Prints a command-line mistake as one line plus the usage hint, and exits 2, as every other
/// error does. clap's own text runs three to six lines, and for `--frame -1` it suggests
/// `-- -1`, which would be wrong advice here: a negative number is simply not a valid value.
/// `--help` and `--version` keep clap's output (on stdout, exit 0).
fn usage_error(e: clap::Error) -> ! {
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        e.exit();
    }
    // The message: clap's first paragraph (a list of missing arguments continues on the
    // following lines), folded into one line.
    let text = e.render().to_string();
    let first = text
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .map(str::trim)
        .collect::<Vec<_>>()
        .join(" ")
        .trim_start_matches("error: ")
        .to_string();
    let usage = subcommand_usage();
    let negative = match e.get(ContextKind::InvalidArg) {
        Some(ContextValue::String(arg)) if arg.parse::<f64>().is_ok() => Some(arg.clone()),
        _ => None,
    };
    let message = match negative {
        Some(arg) => format!("unexpected argument '{arg}': negative numbers are not valid here"),
        None => first,
    };
    eprintln!("vkskin: {message}");
    eprintln!("{usage} (--help for more)");
    std::process::exit(2);
}

/// `usage: vkskin SUBCOMMAND ...` for the subcommand named on the command line, else the
/// top-level usage.
fn subcommand_usage() -> String {
    use clap::CommandFactory;
    let mut cli = cli::Cli::command();
    cli.build();
    let named = std::env::args().nth(1);
    let usage = match named.and_then(|n| cli.find_subcommand_mut(&n).cloned()) {
        Some(mut sub) => sub.render_usage().to_string(),
        None => cli.render_usage().to_string(),
    };
    let usage = usage.lines().next().unwrap_or("").trim();
    format!("usage: {}", usage.trim_start_matches("Usage: "))
}
