//! When a save has finished, from the raw file events of watch mode. A fixed debounce
//! waits the same time after every save; here a save that says it is done (the writer
//! closed the file, or a finished file was renamed into place, as editors save) waits only
//! long enough to merge a burst of such saves, and only a file still being written (data
//! changed, not yet closed) waits for quiet.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use notify::event::{AccessKind, AccessMode, CreateKind, ModifyKind, RenameMode};
use notify::{Event, EventKind};

/// After a finished save: long enough to merge a burst of saves (a writer that saves
/// twice in a row, a rename after a close), short against any bake.
pub const SETTLED: Duration = Duration::from_millis(30);

/// After a change with no sign that the file is finished (a writer that has not closed it,
/// a platform without close events): the quiet that ends a burst of writes.
pub const QUIET: Duration = Duration::from_millis(250);

/// The paths with unsettled changes.
#[derive(Debug, Default)]
pub struct Settle {
    /// Per path: the last change, and whether the file was finished then.
    pending: HashMap<PathBuf, (Instant, bool)>,
}

/// What an event says of its paths' files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Change {
    /// Not a change (opened, read, closed unwritten).
    None,
    /// Changed, maybe still being written.
    Writing,
    /// Changed and finished.
    Finished,
}

fn change(kind: &EventKind) -> Change {
    match kind {
        EventKind::Access(AccessKind::Close(AccessMode::Write)) => Change::Finished,
        EventKind::Access(_) => Change::None,
        // A file renamed into place is whole (a rename's old name is gone: a later event
        // follows for what replaces it).
        EventKind::Modify(ModifyKind::Name(RenameMode::To | RenameMode::Both)) => Change::Finished,
        // A new folder has nothing to bake yet; a new file is being written.
        EventKind::Create(CreateKind::Folder) => Change::Finished,
        _ => Change::Writing,
    }
}

impl Settle {
    /// Note `event`, seen at `now`.
    pub fn note(&mut self, event: &Event, now: Instant) {
        let change = change(&event.kind);
        if change == Change::None {
            return;
        }
        for path in &event.paths {
            self.pending
                .insert(path.clone(), (now, change == Change::Finished));
        }
    }

    /// The paths whose changes have settled by `now`, in path order; they are no longer
    /// pending.
    pub fn take_settled(&mut self, now: Instant) -> Vec<PathBuf> {
        let mut done: Vec<PathBuf> = self
            .pending
            .iter()
            .filter(|(_, (at, finished))| now.duration_since(*at) >= wait(*finished))
            .map(|(p, _)| p.clone())
            .collect();
        done.sort();
        for p in &done {
            self.pending.remove(p);
        }
        done
    }

    /// How long until the next path settles (`None`: nothing pending).
    pub fn next_in(&self, now: Instant) -> Option<Duration> {
        self.pending
            .values()
            .map(|(at, finished)| (*at + wait(*finished)).saturating_duration_since(now))
            .min()
    }

    /// Whether `path` has an unsettled change.
    pub fn is_pending(&self, path: &Path) -> bool {
        self.pending.contains_key(path)
    }
}

fn wait(finished: bool) -> Duration {
    if finished { SETTLED } else { QUIET }
}

#[cfg(test)]
mod tests {
    use super::*;
    use notify::event::DataChange;

    fn event(kind: EventKind, path: &str) -> Event {
        Event::new(kind).add_path(PathBuf::from(path))
    }

    const WRITE: EventKind = EventKind::Modify(ModifyKind::Data(DataChange::Any));
    const CLOSE: EventKind = EventKind::Access(AccessKind::Close(AccessMode::Write));

    #[test]
    fn a_closed_save_settles_at_once_and_an_open_one_waits_for_quiet() {
        let t0 = Instant::now();
        let mut s = Settle::default();
        s.note(&event(WRITE, "a.png"), t0);
        s.note(&event(CLOSE, "a.png"), t0);
        s.note(&event(WRITE, "b.png"), t0);
        assert!(s.take_settled(t0).is_empty());
        assert_eq!(s.next_in(t0), Some(SETTLED));
        let after = t0 + SETTLED;
        assert_eq!(s.take_settled(after), vec![PathBuf::from("a.png")]);
        assert!(!s.is_pending(Path::new("a.png")));
        assert_eq!(s.next_in(after), Some(QUIET - SETTLED));
        assert!(
            s.take_settled(t0 + QUIET - Duration::from_millis(1))
                .is_empty()
        );
        assert_eq!(s.take_settled(t0 + QUIET), vec![PathBuf::from("b.png")]);
        assert_eq!(s.next_in(t0 + QUIET), None);
    }

    #[test]
    fn a_burst_settles_once_after_its_last_save_and_reads_are_not_changes() {
        let t0 = Instant::now();
        let mut s = Settle::default();
        let ms = Duration::from_millis;
        for i in 0..3 {
            s.note(&event(WRITE, "a.png"), t0 + ms(5 * i));
            s.note(&event(CLOSE, "a.png"), t0 + ms(5 * i + 1));
        }
        // The bake's own reads of the input change nothing.
        s.note(
            &event(
                EventKind::Access(AccessKind::Close(AccessMode::Read)),
                "a.png",
            ),
            t0 + ms(20),
        );
        assert!(s.take_settled(t0 + ms(11) + SETTLED - ms(1)).is_empty());
        assert_eq!(s.take_settled(t0 + ms(11) + SETTLED).len(), 1);
        // A rename into place is a finished save; a write after a close reopens it.
        s.note(
            &event(EventKind::Modify(ModifyKind::Name(RenameMode::To)), "b.png"),
            t0,
        );
        s.note(&event(WRITE, "b.png"), t0 + ms(1));
        assert!(s.take_settled(t0 + SETTLED + ms(1)).is_empty());
        assert_eq!(s.take_settled(t0 + ms(1) + QUIET).len(), 1);
    }
}
