//! A read-only view of someone else's playground: the presenter's state arrives after each of
//! its frames and is drawn at this screen's own size; only scrolling and leaving are keys here.

use super::app::{App, Mirror, WatcherKey};
use super::event::AppEvent;
use super::session::{Screen, repaint};
use super::{TuiError, ui};
use std::sync::Arc;
use tokio::sync::mpsc::UnboundedReceiver;
use tokio::sync::watch;

/// Follows `presenter` on `term` until the watcher leaves, its input closes or the presenter
/// stops.
pub async fn follow<B: Screen>(
    mut app: App,
    term: &mut ratatui::Terminal<B>,
    mut input: UnboundedReceiver<AppEvent>,
    mut presenter: watch::Receiver<Option<Arc<Mirror>>>,
) -> Result<(), TuiError> {
    // The watcher's own cursor once it has scrolled; `None` follows the presenter.
    let mut own: Option<usize> = None;
    let mut shown = false;
    loop {
        let latest = presenter.borrow_and_update().clone();
        if let Some(m) = latest {
            app.follow(&m, own);
            shown = true;
        }
        if shown {
            term.draw(|f| ui::draw(f, &mut app))?;
        } else {
            term.draw(|f| {
                let text = ratatui::widgets::Paragraph::new("waiting for the presenter…");
                f.render_widget(text, f.area());
            })?;
        }
        tokio::select! {
            ev = input.recv() => match ev {
                None | Some(AppEvent::Terminate) => return Ok(()),
                Some(AppEvent::Key(k)) => match app.watcher_key(&k) {
                    WatcherKey::Quit => return Ok(()),
                    WatcherKey::Scrolled(to) => own = to,
                    WatcherKey::Ignored => {}
                },
                Some(AppEvent::Resize) => repaint(term)?,
                Some(_) => {}
            },
            changed = presenter.changed() => {
                if changed.is_err() {
                    return Ok(());
                }
            }
        }
    }
}
