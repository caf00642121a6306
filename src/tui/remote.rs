//! A screen on a remote terminal (an SSH client's): the crossterm backend writing into any
//! byte sink, at the size the client last reported rather than the size of this process's
//! terminal; and the escape sequences that take such a terminal over and give it back.

use ratatui::backend::{Backend, ClearType, CrosstermBackend, WindowSize};
use ratatui::buffer::Cell;
use ratatui::layout::{Position, Size};
use std::io::{self, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};

/// The client's size in columns and rows, changed by its window-change requests.
#[derive(Clone, Debug, Default)]
pub struct RemoteSize(Arc<AtomicU32>);

impl RemoteSize {
    pub fn new(cols: u16, rows: u16) -> Self {
        let s = RemoteSize::default();
        s.set(cols, rows);
        s
    }

    /// A size of zero is kept at one cell so that layouts never divide by nothing.
    pub fn set(&self, cols: u16, rows: u16) {
        let packed = (u32::from(cols.max(1)) << 16) | u32::from(rows.max(1));
        self.0.store(packed, Ordering::SeqCst);
    }

    pub fn get(&self) -> Size {
        let v = self.0.load(Ordering::SeqCst);
        Size::new((v >> 16) as u16, (v & 0xffff) as u16)
    }
}

/// The crossterm backend over `W`, sized by the client.
pub struct RemoteBackend<W: Write> {
    inner: CrosstermBackend<W>,
    size: RemoteSize,
}

impl<W: Write> RemoteBackend<W> {
    pub fn new(out: W, size: RemoteSize) -> Self {
        RemoteBackend {
            inner: CrosstermBackend::new(out),
            size,
        }
    }
}

impl<W: Write> Backend for RemoteBackend<W> {
    type Error = io::Error;

    fn draw<'a, I>(&mut self, content: I) -> io::Result<()>
    where
        I: Iterator<Item = (u16, u16, &'a Cell)>,
    {
        self.inner.draw(content)
    }

    fn hide_cursor(&mut self) -> io::Result<()> {
        self.inner.hide_cursor()
    }

    fn show_cursor(&mut self) -> io::Result<()> {
        self.inner.show_cursor()
    }

    /// Asking a remote terminal would need its answer from the input stream; the cursor is
    /// hidden anyway, so the corner is as good an answer.
    fn get_cursor_position(&mut self) -> io::Result<Position> {
        Ok(Position::ORIGIN)
    }

    fn set_cursor_position<P: Into<Position>>(&mut self, position: P) -> io::Result<()> {
        self.inner.set_cursor_position(position)
    }

    fn clear(&mut self) -> io::Result<()> {
        self.inner.clear()
    }

    fn clear_region(&mut self, clear_type: ClearType) -> io::Result<()> {
        self.inner.clear_region(clear_type)
    }

    fn size(&self) -> io::Result<Size> {
        Ok(self.size.get())
    }

    fn window_size(&mut self) -> io::Result<WindowSize> {
        Ok(WindowSize {
            columns_rows: self.size.get(),
            pixels: Size::new(0, 0),
        })
    }

    fn flush(&mut self) -> io::Result<()> {
        Backend::flush(&mut self.inner)
    }
}

/// Alternate screen, bracketed paste, cursor hidden, screen cleared.
pub const ENTER: &[u8] = b"\x1b[?1049h\x1b[?2004h\x1b[?25l\x1b[2J\x1b[H";
/// Paste mode off, main screen back, cursor shown.
pub const LEAVE: &[u8] = b"\x1b[?2004l\x1b[?1049l\x1b[?25h";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_screen_has_the_size_the_client_reported() {
        let size = RemoteSize::new(100, 30);
        let mut term =
            ratatui::Terminal::new(RemoteBackend::new(Vec::<u8>::new(), size.clone())).unwrap();
        term.draw(|f| assert_eq!(f.area().width, 100)).unwrap();
        size.set(60, 20);
        term.draw(|f| {
            assert_eq!((f.area().width, f.area().height), (60, 20));
        })
        .unwrap();
    }
}
