//! The terminal's modes: raw, alternate screen, bracketed paste on, mouse off; and putting
//! them back on every way out (normal exit, panic on the UI thread, Ctrl-C, SIGTERM, SIGHUP),
//! and around a Ctrl+Z suspension.

use ratatui::crossterm::event::{DisableBracketedPaste, DisableMouseCapture, EnableBracketedPaste};
use ratatui::crossterm::terminal::{
    EnterAlternateScreen, LeaveAlternateScreen, disable_raw_mode, enable_raw_mode,
};
use ratatui::crossterm::{cursor, execute};
use std::io::{self, Write};
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether the modes are on (so restoring twice is harmless).
static ACTIVE: AtomicBool = AtomicBool::new(false);

/// Raw mode, alternate screen, bracketed paste; the mouse stays off.
pub fn enter() -> io::Result<()> {
    enable_raw_mode()?;
    let mut out = io::stdout();
    execute!(
        out,
        EnterAlternateScreen,
        EnableBracketedPaste,
        DisableMouseCapture,
        cursor::Hide
    )?;
    ACTIVE.store(true, Ordering::SeqCst);
    Ok(())
}

/// Back to the terminal as it was: cooked mode, main screen, paste mode off, cursor shown.
pub fn restore() {
    if !ACTIVE.swap(false, Ordering::SeqCst) {
        return;
    }
    let mut out = io::stdout();
    let _ = execute!(
        out,
        DisableBracketedPaste,
        LeaveAlternateScreen,
        cursor::Show
    );
    let _ = out.flush();
    let _ = disable_raw_mode();
}

/// Restores the terminal before a panic on the UI thread is reported. Panics elsewhere (an
/// episode's task) are caught by the runtime and shown in the playground, so they stay quiet
/// here rather than scribble over the screen.
pub fn install_panic_hook() {
    let ui = std::thread::current().id();
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if std::thread::current().id() == ui {
            restore();
            previous(info);
        } else if !ACTIVE.load(Ordering::SeqCst) {
            previous(info);
        }
    }));
}

/// Ctrl+Z: give the terminal back, stop the process like any job, and take the terminal again
/// when the shell resumes it.
pub fn suspend() -> io::Result<()> {
    restore();
    #[cfg(unix)]
    {
        signal_hook::low_level::raise(signal_hook::consts::SIGTSTP)?;
    }
    enter()
}

/// Restores the terminal when dropped (the normal way out and early returns).
pub struct Guard;

impl Drop for Guard {
    fn drop(&mut self) {
        restore();
    }
}
