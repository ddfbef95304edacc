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
    install_signal_cleanup(); // Ctrl-C removes half-written outputs
                              // The input limit is the library's setting; the environment variable is the program's.
    if let Some(limit) = std::env::var("VKSKIN_MAX_INPUT_BYTES")
        .ok()
        .and_then(|s| s.trim().parse::<u64>().ok())
    {
        vkskin::input::set_max_input_bytes(limit);
    }
    let level = std::env::var("VKSKIN_LOG").unwrap_or_default();
    let logger: &'static StderrLogger = Box::leak(Box::new(StderrLogger {
        warnings: AtomicUsize::new(0),
        everyone_at_info: level == "info",
        own_at_info: level != "warn",
    }));
    if log::set_logger(logger).is_ok() {
        log::set_max_level(log::LevelFilter::Info);
    }

    let args = match cli::Cli::try_parse_from(help_help(std::env::args_os().collect())) {
        Ok(args) => args,
        Err(e) => usage_error(e),
    };
    if let Err(e) = cli::run(args) {
        // The library's line, with the flags the program knows put back in (`cli::hint`).
        eprintln!("vkskin: {}", cli::hint::message(&*e));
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

/// On SIGINT, SIGTERM or SIGHUP, removes every temporary output still open
/// ([`vkskin::output::remove_temporaries_on_signal`]), then exits with 128 + the signal's number
/// (130, 143, 129), as a shell reports a process it stopped. The handler is the program's, not
/// the library's: a process has one handler per signal, and which one is its program's choice
/// (an engine using vkskin keeps its own).
fn install_signal_cleanup() {
    #[cfg(unix)]
    {
        extern "C" fn on_signal(signal: libc::c_int) {
            // `false`: a PNG sequence's frames are moving into place; the library raises the
            // signal again once they are, and this handler runs a second time.
            if vkskin::output::remove_temporaries_on_signal(signal) {
                // SAFETY: `_exit` is async-signal-safe (`exit` is not: it runs atexit handlers
                // and flushes stdio, which may hold locks the interrupted code held).
                unsafe { libc::_exit(128 + signal) };
            }
        }
        for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            // SAFETY: a zeroed sigaction is a valid "no flags, empty mask" value; the handler
            // does only async-signal-safe work (see `remove_temporaries_on_signal`).
            unsafe {
                let mut action: libc::sigaction = std::mem::zeroed();
                action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
                libc::sigemptyset(&mut action.sa_mask);
                // A deferred signal returns to the interrupted call: restarted, not failed with
                // EINTR.
                action.sa_flags = libc::SA_RESTART;
                libc::sigaction(signal, &action, std::ptr::null_mut());
            }
        }
    }
}

/// Prints a command-line mistake as one line plus the usage hint, and exits 2, as every other
/// error does. clap's own text runs three to six lines, and for `--frame -1` it suggests
/// `-- -1`, which would be wrong advice here: a negative number is simply not a valid value.
/// Its "a similar argument exists" tips (`--frmae`, `rendr`) are kept, on the same line.
/// `--help` and `--version` keep clap's output (on stdout, exit 0), and a failed write of it
/// (`--help > /dev/full`) is an error like any other.
fn usage_error(e: clap::Error) -> ! {
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        // Not `e.exit()`: it ignores a failed write and exits 0, so `vkskin --help > /dev/full`
        // would claim success with nothing written. stdout is line-buffered: flush the rest.
        use std::io::Write as _;
        let printed = e.print().and_then(|()| std::io::stdout().flush());
        if let Err(w) = printed {
            eprintln!("vkskin: cannot write to standard output: {w}");
            std::process::exit(2);
        }
        std::process::exit(e.exit_code());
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
    let message = match (negative, forgotten_output(&e)) {
        (Some(arg), _) => {
            format!("unexpected argument '{arg}': negative numbers are not valid here")
        }
        (None, Some(message)) => message,
        (None, None) => match not_a_command(&e) {
            Some(message) => message,
            None => whole_number(&e, first) + &did_you_mean(&e),
        },
    };
    eprintln!("vkskin: {message}");
    eprintln!("{usage} (--help for more)");
    std::process::exit(2);
}

/// clap's "did you mean" (`--frmae` → `--frame`, `rendr` → `render`, a value's near miss), as
/// the end of the one line: `; a similar argument exists: '--frame'`. Empty when clap has no
/// suggestion. clap's other tips are left out: the one for an unknown `-x` is to pass it after
/// `--`, which is wrong advice for a mistyped flag.
fn did_you_mean(e: &clap::Error) -> String {
    let mut out = String::new();
    for (kind, what) in [
        (ContextKind::SuggestedSubcommand, "subcommand"),
        (ContextKind::SuggestedArg, "argument"),
        (ContextKind::SuggestedValue, "value"),
    ] {
        let names: Vec<String> = match e.get(kind) {
            Some(ContextValue::String(s)) => vec![s.clone()],
            Some(ContextValue::Strings(v)) => v.clone(),
            _ => continue,
        };
        let quoted: Vec<String> = names.iter().map(|n| format!("'{n}'")).collect();
        match quoted.len() {
            0 => {}
            1 => out += &format!("; a similar {what} exists: {}", quoted[0]),
            _ => out += &format!("; similar {what}s exist: {}", quoted.join(", ")),
        }
    }
    out
}

/// For `render walk.bvh out.png` (no `-o`): the second file was taken as a clip for a crowd,
/// and clap, asked for `--output` and `--crowd`, would say that `--crowd` is required. The
/// mistake is the missing `-o`: say that, and what became of the file.
fn forgotten_output(e: &clap::Error) -> Option<String> {
    // `skin walk.bvh out.obj`, `mannequin walk.bvh M.obj`: a second file where the command
    // takes one, and the command writes an output.
    if e.kind() == ErrorKind::UnknownArgument {
        let Some(ContextValue::String(arg)) = e.get(ContextKind::InvalidArg) else {
            return None;
        };
        if arg.starts_with('-') || !subcommand_takes_output() {
            return None;
        }
        let shown = vkskin::input::escaped(arg);
        return Some(format!(
            "-o is missing: to write {shown}, give -o {shown} (the command reads one file)"
        ));
    }
    if e.kind() != ErrorKind::MissingRequiredArgument {
        return None;
    }
    let missing = match e.get(ContextKind::InvalidArg) {
        Some(ContextValue::Strings(v)) => v.clone(),
        _ => return None,
    };
    if !missing.iter().any(|m| m.starts_with("--output")) {
        return None;
    }
    // Parse again without validation, to see what the positional arguments became.
    use clap::CommandFactory;
    let matches = cli::Cli::command()
        .ignore_errors(true)
        .try_get_matches()
        .ok()?;
    let (_, sub) = matches.subcommand()?;
    if sub.value_source("crowd") == Some(clap::parser::ValueSource::CommandLine) {
        return None; // a crowd was asked for: the files are its clips, only -o is missing
    }
    let more: Vec<String> = sub
        .try_get_many::<std::path::PathBuf>("more")
        .ok()
        .flatten()?
        .map(|p| vkskin::input::shown_path(p))
        .collect();
    let last = more.last()?;
    Some(format!(
        "-o is missing: to write {last}, give -o {last} (a second file after FILE is read as \
         another clip for --crowd N)"
    ))
}

/// Whether the subcommand named on the command line has an `-o`/`--output`.
fn subcommand_takes_output() -> bool {
    use clap::CommandFactory;
    let cli = cli::Cli::command();
    std::env::args()
        .nth(1)
        .and_then(|n| cli.find_subcommand(&n).cloned())
        .is_some_and(|sub| sub.get_arguments().any(|a| a.get_id() == "output"))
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

/// `vkskin help --help` (or `help render --help`): clap's `help` takes subcommand names only,
/// and said "unrecognized subcommand '--help'". Asking for help about help is asking for help:
/// the `--help` is dropped, so that `help` prints what it prints without it.
fn help_help(mut args: Vec<std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    if args.get(1).is_some_and(|a| a == "help") {
        let mut kept = args.drain(..2).collect::<Vec<_>>();
        kept.extend(args.into_iter().filter(|a| a != "--help" && a != "-h"));
        return kept;
    }
    args
}

/// `vkskin walk.bvh`: a file where the subcommand goes (an existing file, or a name ending in
/// `.bvh`) is named as such, with the two commands a user most likely meant; clap said only
/// "unrecognized subcommand 'walk.bvh'".
fn not_a_command(e: &clap::Error) -> Option<String> {
    if e.kind() != ErrorKind::InvalidSubcommand {
        return None;
    }
    let Some(ContextValue::String(arg)) = e.get(ContextKind::InvalidSubcommand) else {
        return None;
    };
    let path = std::path::Path::new(arg);
    let bvh = path
        .extension()
        .is_some_and(|x| x.eq_ignore_ascii_case("bvh"));
    if !bvh && !path.is_file() {
        return None;
    }
    let shown = vkskin::input::escaped(arg);
    Some(format!(
        "'{shown}' is not a command: try vkskin info {shown} or vkskin render {shown} -o out.png"
    ))
}

/// A whole number that did not parse (`--frame 1e3`, `--cycles 2.5`): clap passes on the
/// standard library's "invalid digit found in string", which says nothing of what is wanted.
/// The line says it: a whole number, and for frames that they are counted 0, 1, 2, ...
fn whole_number(e: &clap::Error, first: String) -> String {
    const RUST_TEXTS: [&str; 2] = [
        "invalid digit found in string",
        "number too large to fit in target type",
    ];
    if e.kind() != ErrorKind::ValueValidation || !RUST_TEXTS.iter().any(|t| first.contains(t)) {
        return first;
    }
    let frames = matches!(
        e.get(ContextKind::InvalidArg),
        Some(ContextValue::String(arg)) if arg.starts_with("--frame")
    );
    let wanted = if frames {
        "expected a whole frame number (0, 1, 2, ...)"
    } else {
        "expected a whole number"
    };
    RUST_TEXTS
        .iter()
        .fold(first, |text, rust| text.replace(rust, wanted))
}
