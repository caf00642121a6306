//! The fuzz loop: a deterministic proptest runner per target, a watchdog thread that aborts
//! the process when one input runs past its deadline, and a per-thread allocation peak.

use proptest::strategy::Strategy;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::fmt::{Debug, Write};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// Inputs per target at weight 1 when `INFOSEEKER_FUZZ_CASES` is unset: a pass of seconds.
const DEFAULT_CASES: f64 = 300.0;

/// Longest time one input may take (generous: the machine may be busy with builds).
const DEADLINE: Duration = Duration::from_secs(10);

/// Most memory one input may hold at once on its thread, beyond what was held before it.
const MEMORY_LIMIT: isize = 32 << 20;

/// The number of inputs a target of `weight` runs.
pub fn cases(weight: f64) -> u32 {
    let base = std::env::var("INFOSEEKER_FUZZ_CASES")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v > 0.0)
        .unwrap_or(DEFAULT_CASES);
    (base * weight).clamp(1.0, f64::from(u32::MAX)) as u32
}

fn seed() -> [u8; 32] {
    let n: u64 = std::env::var("INFOSEEKER_FUZZ_SEED")
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(15);
    let mut s = [0u8; 32];
    s[..8].copy_from_slice(&n.to_le_bytes());
    s
}

/// Runs `check` on `cases(weight)` inputs drawn from `strategy`. A failing input is shrunk
/// and reported; a panic inside `check` is a failure like any other.
pub fn fuzz<S>(
    name: &str,
    weight: f64,
    strategy: S,
    check: impl Fn(&S::Value) -> Result<(), TestCaseError>,
) where
    S: Strategy,
    S::Value: Debug,
{
    quiet_panics();
    let cases = cases(weight);
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 4096,
        ..Config::default()
    };
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &seed());
    let mut runner = TestRunner::new_with_rng(config, rng);
    let slot = watchdog().register(name);
    let started = Instant::now();
    let result = runner.run(&strategy, |input| {
        let armed = slot.arm(&input);
        let before = reset_peak();
        let r = check(&input);
        let held = peak() - before;
        drop(armed);
        r?;
        if held > MEMORY_LIMIT {
            return Err(TestCaseError::fail(format!(
                "held {} MiB for one input (limit {} MiB)",
                held >> 20,
                MEMORY_LIMIT >> 20
            )));
        }
        Ok(())
    });
    println!(
        "fuzz {name}: {cases} inputs in {:.2} s",
        started.elapsed().as_secs_f64()
    );
    if let Err(e) = result {
        panic!("fuzz {name}: {e}");
    }
}

/// One line per panic instead of a backtrace each: proptest catches the panics of a failing
/// input and of every step that shrinks it, and reports the smallest input itself.
fn quiet_panics() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        std::panic::set_hook(Box::new(|info| {
            let at = info
                .location()
                .map(|l| format!("{}:{}", l.file(), l.line()))
                .unwrap_or_default();
            let msg = info
                .payload()
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| info.payload().downcast_ref::<String>().cloned())
                .unwrap_or_default();
            eprintln!("panic at {at}: {msg}");
        }));
    });
}

// ------------------------------------------------------------------ the watchdog

/// What one fuzzing thread is doing: the input under test and since when.
pub struct Slot {
    name: String,
    current: Mutex<Option<(Instant, String)>>,
}

impl Slot {
    /// Starts the clock on `input`; the clock stops when the guard drops (also when the
    /// check panics and proptest catches it).
    fn arm(&self, input: &dyn Debug) -> Armed<'_> {
        let mut text = Bounded(String::new());
        let _ = write!(text, "{input:?}");
        *self.current.lock().unwrap() = Some((Instant::now(), text.0));
        Armed(self)
    }
}

struct Armed<'a>(&'a Slot);

impl Drop for Armed<'_> {
    fn drop(&mut self) {
        if let Ok(mut c) = self.0.current.lock() {
            *c = None;
        }
    }
}

/// A `fmt::Write` that keeps the first 4 KiB and stops the formatting there.
struct Bounded(String);

impl Write for Bounded {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        if self.0.len() + s.len() > 4096 {
            return Err(std::fmt::Error);
        }
        self.0.push_str(s);
        Ok(())
    }
}

pub struct Watchdog {
    slots: Mutex<Vec<Arc<Slot>>>,
}

impl Watchdog {
    fn register(&self, name: &str) -> Arc<Slot> {
        let slot = Arc::new(Slot {
            name: name.to_string(),
            current: Mutex::new(None),
        });
        self.slots.lock().unwrap().push(slot.clone());
        slot
    }
}

/// The process's watchdog: every 100 ms it looks at each slot, and aborts the whole test
/// process (naming the target and input) when an input has run past the deadline. A hang
/// cannot be unwound from another thread; aborting is what makes it a failure, not a stall.
fn watchdog() -> &'static Watchdog {
    static W: OnceLock<&'static Watchdog> = OnceLock::new();
    W.get_or_init(|| {
        let w: &'static Watchdog = Box::leak(Box::new(Watchdog {
            slots: Mutex::new(Vec::new()),
        }));
        std::thread::spawn(move || {
            loop {
                std::thread::sleep(Duration::from_millis(100));
                for s in w.slots.lock().unwrap().iter() {
                    if let Some((since, input)) = s.current.lock().unwrap().as_ref()
                        && since.elapsed() > DEADLINE
                    {
                        eprintln!(
                            "fuzz {}: HANG, one input ran for more than {} s: {input}",
                            s.name,
                            DEADLINE.as_secs()
                        );
                        std::process::abort();
                    }
                }
            }
        });
        w
    })
}

// ------------------------------------------------------------------ memory

/// The system allocator, counting the bytes each thread holds and their peak.
struct Counting;

thread_local! {
    static HELD: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn account(delta: isize) {
    let _ = HELD.try_with(|h| {
        let now = h.get() + delta;
        h.set(now);
        let _ = PEAK.try_with(|p| p.set(p.get().max(now)));
    });
}

/// Starts a new peak at what the thread holds now, and returns that.
fn reset_peak() -> isize {
    let now = HELD.with(Cell::get);
    PEAK.with(|p| p.set(now));
    now
}

fn peak() -> isize {
    PEAK.with(Cell::get)
}

// SAFETY: every call is passed on to the system allocator unchanged; the counting touches only
// const-initialised thread-locals without destructors, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is the system allocator's.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            account(layout.size() as isize);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) };
        account(-(layout.size() as isize));
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as above.
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            account(layout.size() as isize);
        }
        p
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as above.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            account(new_size as isize - layout.size() as isize);
        }
        p
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

// ------------------------------------------------------------------ inputs

/// Random text: arbitrary Unicode, printable ASCII, and the characters parsers split on.
pub fn random_text() -> impl Strategy<Value = String> {
    proptest::prop_oneof![
        proptest::string::string_regex("(?s).{0,80}").unwrap(),
        proptest::string::string_regex("[ -~]{0,120}").unwrap(),
        proptest::string::string_regex("[{}\\[\\]\",:.0-9a-zA-Z \\n\\\\'`#=-]{0,160}").unwrap(),
    ]
}

/// One edit of a valid input.
#[derive(Clone, Debug)]
pub enum Edit {
    Insert(usize, char),
    Delete(usize),
    Replace(usize, char),
    Truncate(usize),
    Duplicate(usize, usize),
    Upper(usize),
}

/// Characters that break parsers: quotes, brackets, separators, escapes, controls, wide and
/// combining characters, and digits and signs.
const NOISE: &[char] = &[
    '"', '\'', '`', '{', '}', '[', ']', '(', ')', ',', '.', ':', ';', '-', '+', '0', '9', ' ',
    '\t', '\n', '\r', '\\', '\u{1b}', '\u{7}', '\0', 'é', '語', '\u{301}', '\u{feff}', '🦀', '#',
    '=', 'e', 'E',
];

pub fn edits() -> impl Strategy<Value = Vec<Edit>> {
    use proptest::prelude::*;
    let ch = proptest::prop_oneof![
        4 => proptest::sample::select(NOISE),
        1 => any::<char>(),
    ];
    let edit = proptest::prop_oneof![
        (any::<usize>(), ch.clone()).prop_map(|(i, c)| Edit::Insert(i, c)),
        any::<usize>().prop_map(Edit::Delete),
        (any::<usize>(), ch).prop_map(|(i, c)| Edit::Replace(i, c)),
        any::<usize>().prop_map(Edit::Truncate),
        (any::<usize>(), 1usize..16).prop_map(|(i, n)| Edit::Duplicate(i, n)),
        any::<usize>().prop_map(Edit::Upper),
    ];
    proptest::collection::vec(edit, 0..5)
}

/// `text` with `edits` applied (positions taken modulo the length, in characters).
pub fn apply(text: &str, edits: &[Edit]) -> String {
    let mut c: Vec<char> = text.chars().collect();
    for e in edits {
        let at = |i: usize, len: usize| if len == 0 { 0 } else { i % len };
        match *e {
            Edit::Insert(i, ch) => {
                let i = at(i, c.len() + 1);
                c.insert(i, ch);
            }
            Edit::Delete(i) if !c.is_empty() => {
                let i = at(i, c.len());
                c.remove(i);
            }
            Edit::Replace(i, ch) if !c.is_empty() => {
                let i = at(i, c.len());
                c[i] = ch;
            }
            Edit::Truncate(i) => {
                let i = at(i, c.len() + 1);
                c.truncate(i);
            }
            Edit::Duplicate(i, n) if !c.is_empty() => {
                let i = at(i, c.len());
                let piece: Vec<char> = c[i..(i + n).min(c.len())].to_vec();
                c.splice(i..i, piece);
            }
            Edit::Upper(i) if !c.is_empty() => {
                let i = at(i, c.len());
                c[i] = c[i].to_ascii_uppercase();
            }
            _ => {}
        }
    }
    c.into_iter().collect()
}

/// Valid inputs from `valid`, with noise.
pub fn noisy<S>(valid: S) -> impl Strategy<Value = String>
where
    S: Strategy<Value = String>,
{
    use proptest::prelude::*;
    (valid, edits()).prop_map(|(v, e)| apply(&v, &e))
}

/// A byte-level view of `text` cut at `at` (possibly inside a UTF-8 character), as a
/// network read or a truncated file would deliver it.
pub fn cut(bytes: &[u8], at: usize) -> &[u8] {
    &bytes[..at % (bytes.len() + 1)]
}
