//! The viewer's process hook for a lost X connection: the program's, not the library's (a
//! library that installs a panic hook or an Xlib handler would change its host's process).

/// Makes a lost X connection (the X server ended, the display closed) one line and exit code 2,
/// as a lost surface is. The window system notices it in one of two places, whichever talks to
/// the server first:
/// - Xlib calls its "fatal I/O error" handler, whose default prints Xlib's own text and exits
///   with 1. winit has loaded Xlib by the time its event loop exists: this finds that copy
///   (`RTLD_NOLOAD`: never loads a second one) and sets the handler (without Xlib loaded, as
///   on Wayland, there is none to set). The handler must not return (Xlib would exit anyway);
/// - winit's own X11 calls (`set_title`, ...) panic on a broken connection: a panic hook turns a
///   panic inside winit's X11 code into the same line. Any other panic goes to the hook that was
///   there before.
///
/// Either way the process ends there, and the GPU objects go with it.
pub fn exit_on_lost_x_connection() {
    fn lost_line() -> ! {
        use std::io::Write as _;
        let display = std::env::var("DISPLAY").unwrap_or_default();
        let _ = writeln!(
            std::io::stderr(),
            "vkskin: the connection to the X server (DISPLAY={display:?}) was lost; the viewer ends"
        );
        std::process::exit(2)
    }
    let before = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let in_x11 = info.location().is_some_and(|l| {
            let file = l.file().replace('\\', "/");
            file.contains("/winit-") && file.contains("/x11/")
        });
        if in_x11 {
            lost_line();
        }
        before(info)
    }));
    #[cfg(target_os = "linux")]
    {
        type Handler = unsafe extern "C" fn(*mut std::ffi::c_void) -> std::ffi::c_int;
        type SetHandler = unsafe extern "C" fn(Option<Handler>) -> Option<Handler>;

        unsafe extern "C" fn lost(_display: *mut std::ffi::c_void) -> std::ffi::c_int {
            lost_line()
        }

        // SAFETY: dlopen/dlsym with NUL-terminated names; the symbol, when found, is Xlib's
        // `XSetIOErrorHandler`, whose C signature `Handler`/`SetHandler` spell. The handle is
        // never closed (the library stays loaded for the process anyway).
        unsafe {
            let lib = libc::dlopen(c"libX11.so.6".as_ptr(), libc::RTLD_NOW | libc::RTLD_NOLOAD);
            if lib.is_null() {
                return;
            }
            let set = libc::dlsym(lib, c"XSetIOErrorHandler".as_ptr());
            if set.is_null() {
                return;
            }
            let set: SetHandler = std::mem::transmute(set);
            set(Some(lost));
        }
    }
}
