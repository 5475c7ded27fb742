//! Feedback on long work, on stderr: a bar when stderr is a terminal, otherwise one line
//! per stage; nothing with `--quiet`. A command drives a [`Progress`] with "stage name,
//! done, total" ([`Progress::stage`], [`Progress::update`]); the bar shows the stage, what
//! is done of it, the time elapsed, the rate and an estimate of the time left
//! ([`status`]), redrawn at most ten times a second ([`Throttle`]) and every half second
//! while nothing moves. A wgpu or CPU evaluator drives the current stage per evaluated
//! chunk through [`Progress::flight_hook`]. `run`'s bar is its own ([`super::run_bar`]),
//! built from the same parts. Both write through the one writer ([`super::out`]): bars by
//! [`super::out::bar`], lines by [`super::out::Stderr`].

use std::io::{IsTerminal, Write};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use super::out::errln;
use crate::session::FlightHook;

/// How often a bar redraws at most.
pub const REDRAW_EVERY: Duration = Duration::from_millis(100);

/// How often a bar redraws while nothing moves (its clock and estimate keep going).
pub const TICK_EVERY: Duration = Duration::from_millis(500);

/// `4.2 s`, `3 min 05 s`, `2 h 07 min`.
pub fn duration(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s < 59.95 {
        format!("{s:.1} s")
    } else if s < 3600.0 {
        let s = s.round() as u64;
        format!("{} min {:02} s", s / 60, s % 60)
    } else {
        let m = (s / 60.0).round() as u64;
        format!("{} h {:02} min", m / 60, m % 60)
    }
}

/// `x` with three significant digits and an SI prefix: `1.23 G`, `456 k`, `12.0`.
pub fn si(x: f64) -> String {
    let (v, p) = [(1e12, " T"), (1e9, " G"), (1e6, " M"), (1e3, " k")]
        .into_iter()
        .find(|&(scale, _)| x >= scale)
        .map_or((x, ""), |(scale, p)| (x / scale, p));
    let digits = if v >= 100.0 {
        0
    } else if v >= 10.0 {
        1
    } else {
        2
    };
    format!("{v:.digits$}{p}")
}

/// The time left at the rate so far: `(total - done) × elapsed / done`; `None` before
/// anything is done. Nothing is left once `done` reaches `total`.
pub fn eta(done: f64, total: f64, elapsed: Duration) -> Option<Duration> {
    (done > 0.0)
        .then(|| Duration::from_secs_f64(elapsed.as_secs_f64() * (total - done).max(0.0) / done))
}

/// `1200/4000 drones · 3.2 s · 375 drones/s · ETA 7.5 s`: `done` of `total` `unit` in
/// `elapsed`, the rate and the time left; with `total` 0 (not known), the elapsed time
/// alone (and the rate, if anything is done).
pub fn status(done: u64, total: u64, unit: &str, elapsed: Duration) -> String {
    let secs = elapsed.as_secs_f64();
    let rate = (done > 0 && secs > 0.0).then(|| format!(" · {} {unit}/s", si(done as f64 / secs)));
    if total == 0 {
        return format!("{}{}", duration(elapsed), rate.unwrap_or_default());
    }
    let left = eta(done as f64, total as f64, elapsed).map_or("?".into(), duration);
    format!(
        "{done}/{total} {unit} · {}{} · ETA {left}",
        duration(elapsed),
        rate.unwrap_or_default()
    )
}

/// Decides when a display redraws: not before `after` has passed since the work began,
/// then at most once per `every`. Times are given, so that a test can drive it.
#[derive(Clone, Copy, Debug)]
pub struct Throttle {
    every: Duration,
    after: Duration,
    last: Option<Instant>,
}

impl Throttle {
    /// Redraws at most once per `every`, none in the first `after` of a piece of work.
    pub fn new(every: Duration, after: Duration) -> Throttle {
        Throttle {
            every,
            after,
            last: None,
        }
    }

    /// Whether to redraw at `now`, for work that began at `began`; a yes counts as a
    /// redraw.
    pub fn ready(&mut self, began: Instant, now: Instant) -> bool {
        let late = now.saturating_duration_since(began) >= self.after;
        let spaced = self
            .last
            .is_none_or(|l| now.saturating_duration_since(l) >= self.every);
        let go = late && spaced;
        if go {
            self.last = Some(now);
        }
        go
    }
}

/// Where a [`Progress`] shows itself.
enum Show {
    Bar(indicatif::ProgressBar),
    Lines(Box<dyn Write + Send>),
    Nothing,
}

/// The stage in progress and what is done of it.
struct State {
    command: &'static str,
    began: Instant,
    stage: Option<String>,
    stage_began: Instant,
    done: u64,
    total: u64,
    unit: &'static str,
    /// Drones of the stage's batches that have landed; the batch in flight's most.
    flown: u64,
    in_batch: u64,
    throttle: Throttle,
    /// Lines mode: a line at each tenth of the stage too ([`Progress::with_tenths`]).
    tenths: bool,
    tenth: u64,
    show: Show,
}

impl State {
    fn text(&self, now: Instant) -> String {
        let stage = self.stage.as_deref().unwrap_or("");
        let at = status(
            self.done,
            self.total,
            self.unit,
            now.saturating_duration_since(self.stage_began),
        );
        format!("{}: {stage}: {at}", self.command)
    }

    fn line(&mut self, text: String) {
        if let Show::Lines(w) = &mut self.show {
            let _ = writeln!(w, "{text}");
            let _ = w.flush();
        }
    }
}

/// A command's progress: its stage, what is done of it and the time left, as a bar on
/// a terminal or one line per stage otherwise. Cheap to clone; every clone shows the same.
#[derive(Clone)]
pub struct Progress {
    state: Arc<Mutex<State>>,
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    /// `command`'s progress on stderr: a bar on a terminal, else lines; nothing if `quiet`.
    pub fn new(command: &'static str, quiet: bool) -> Progress {
        let show = if quiet {
            Show::Nothing
        } else if std::io::stderr().is_terminal() {
            Show::Bar(super::out::bar(1))
        } else {
            Show::Lines(Box::new(super::out::Stderr))
        };
        Progress::showing(command, show)
    }

    /// `command`'s progress as lines written to `w` (for tests, say).
    #[cfg_attr(not(test), allow(dead_code, reason = "for tests, and a command's log"))]
    pub fn to_writer(command: &'static str, w: Box<dyn Write + Send>) -> Progress {
        Progress::showing(command, Show::Lines(w))
    }

    fn showing(command: &'static str, show: Show) -> Progress {
        let now = Instant::now();
        let bar = match &show {
            Show::Bar(b) => Some(b.clone()),
            _ => None,
        };
        let state = Arc::new(Mutex::new(State {
            command,
            began: now,
            stage: None,
            stage_began: now,
            done: 0,
            total: 0,
            unit: "",
            flown: 0,
            in_batch: 0,
            throttle: Throttle::new(REDRAW_EVERY, Duration::ZERO),
            tenths: false,
            tenth: 0,
            show,
        }));
        if let Some(b) = &bar {
            let s = state.clone();
            let style = indicatif::ProgressStyle::with_template("{bar:20} {status}")
                .expect("a valid template")
                .with_key(
                    "status",
                    move |_: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let text = lock(&s).text(Instant::now());
                        let _ = w.write_str(&text);
                    },
                );
            b.set_style(style);
            b.enable_steady_tick(TICK_EVERY);
        }
        Progress { state, bar }
    }

    /// In lines mode, a line at each tenth of a stage besides its first (a long stage's
    /// estimate of the time left, in a log).
    pub fn with_tenths(self) -> Progress {
        lock(&self.state).tenths = true;
        self
    }

    /// Whether a bar is drawn (stderr is a terminal).
    pub fn is_bar(&self) -> bool {
        self.bar.is_some()
    }

    /// `done` of `total` `unit` (0: not known) of stage `name`. A new name starts a new
    /// stage, its clock at zero: in lines mode, a line, `COMMAND [ELAPSED]: NAME` (the
    /// command's time so far), so the name says what the stage is.
    pub fn stage(&self, name: &str, done: u64, total: u64, unit: &'static str) {
        self.stage_at(name, done, total, unit, Instant::now());
    }

    /// [`Progress::stage`] at `now`.
    pub fn stage_at(&self, name: &str, done: u64, total: u64, unit: &'static str, now: Instant) {
        let mut s = lock(&self.state);
        if s.stage.as_deref() != Some(name) {
            s.stage = Some(name.to_string());
            s.stage_began = now;
            (s.flown, s.in_batch, s.tenth) = (0, 0, 0);
            let since = now.saturating_duration_since(s.began);
            let text = format!("{} [{}]: {name}", s.command, duration(since));
            s.line(text);
        }
        (s.done, s.total, s.unit) = (done, total, unit);
        self.moved(s, now);
    }

    /// `done` of the current stage's total.
    pub fn update(&self, done: u64) {
        self.update_at(done, Instant::now());
    }

    /// [`Progress::update`] at `now`.
    pub fn update_at(&self, done: u64, now: Instant) {
        let mut s = lock(&self.state);
        s.done = done;
        self.moved(s, now);
    }

    /// Redraws (throttled) after a move; in lines mode, a line at a new tenth if asked.
    fn moved(&self, mut s: MutexGuard<'_, State>, now: Instant) {
        if s.tenths && s.total > 0 {
            let tenth = (10 * s.done / s.total).min(10);
            if tenth > s.tenth {
                s.tenth = tenth;
                let text = s.text(now);
                s.line(text);
            }
        }
        let began = s.stage_began;
        let draw = s.throttle.ready(began, now);
        let (done, total) = (s.done, s.total.max(1));
        // The bar draws through the state, so the state is unlocked first.
        drop(s);
        if let (Some(b), true) = (&self.bar, draw) {
            b.set_length(total);
            b.set_position(done);
        }
    }

    /// A hook that moves the current stage by the drones an evaluator flies: `done` is the
    /// drones of the stage's batches landed so far.
    pub fn flight_hook(&self) -> FlightHook {
        let p = self.clone();
        FlightHook::new(move |done, total| {
            let now = Instant::now();
            let mut s = lock(&p.state);
            s.in_batch = s.in_batch.max(done);
            s.done = s.done.max(s.flown + s.in_batch);
            if done == total {
                s.flown += total;
                s.in_batch = 0;
            }
            p.moved(s, now);
        })
    }

    /// Prints `text` on stderr above the bar (or as a line).
    pub fn println(&self, text: &str) {
        match &self.bar {
            Some(b) => b.suspend(|| errln!("{text}")),
            None => {
                if !matches!(lock(&self.state).show, Show::Nothing) {
                    errln!("{text}");
                }
            }
        }
    }

    /// Takes the bar off the terminal (the work is done or failed).
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// `m` locked, even if a thread panicked holding it (the state is only for display).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_rates_and_estimates_read_as_people_write_them() {
        assert_eq!(duration(Duration::from_millis(4_240)), "4.2 s");
        assert_eq!(duration(Duration::from_secs(185)), "3 min 05 s");
        assert_eq!(
            duration(Duration::from_secs(2 * 3600 + 7 * 60 + 10)),
            "2 h 07 min"
        );
        assert_eq!(si(1_630.0), "1.63 k");
        assert_eq!(si(45_600_000.0), "45.6 M");
        assert_eq!(si(12.0), "12.0");
        assert_eq!(eta(0.0, 10.0, Duration::from_secs(5)), None);
        assert_eq!(
            eta(1.0, 4.0, Duration::from_secs(2)),
            Some(Duration::from_secs(6))
        );
        assert_eq!(eta(5.0, 4.0, Duration::from_secs(2)), Some(Duration::ZERO));
        assert_eq!(
            status(1200, 4000, "drones", Duration::from_secs(3)),
            "1200/4000 drones · 3.0 s · 400 drones/s · ETA 7.0 s"
        );
        assert_eq!(
            status(0, 4000, "drones", Duration::from_secs(3)),
            "0/4000 drones · 3.0 s · ETA ?"
        );
        assert_eq!(
            status(0, 0, "drones", Duration::from_secs(70)),
            "1 min 10 s"
        );
    }

    #[test]
    fn the_throttle_waits_a_second_then_redraws_ten_times_a_second_at_most() {
        let t0 = Instant::now();
        let ms = |n| t0 + Duration::from_millis(n);
        let mut t = Throttle::new(REDRAW_EVERY, Duration::from_secs(1));
        let drawn: Vec<u64> = (0..=2000)
            .step_by(10)
            .filter(|&n| t.ready(t0, ms(n)))
            .collect();
        assert_eq!(drawn.first(), Some(&1000));
        assert_eq!(drawn.len(), 11, "{drawn:?}");
        assert!(drawn.windows(2).all(|w| w[1] - w[0] >= 100));
        // Work that began later waits its own second.
        let mut t = Throttle::new(REDRAW_EVERY, Duration::from_secs(1));
        assert!(!t.ready(ms(5000), ms(5999)));
        assert!(t.ready(ms(5000), ms(6000)));
    }

    #[derive(Clone, Default)]
    struct Sink(Arc<Mutex<Vec<u8>>>);

    impl Write for Sink {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn lines_mode_writes_a_line_per_stage_and_tenths_when_asked() {
        let sink = Sink::default();
        let p = Progress::to_writer("bench", Box::new(sink.clone()));
        let t0 = Instant::now();
        p.stage_at("cpu", 0, 100, "drones", t0);
        for d in (0..=100).step_by(5) {
            p.update_at(d, t0 + Duration::from_millis(d));
        }
        p.stage_at("host", 0, 0, "", t0 + Duration::from_secs(2));
        p.stage_at("host", 0, 0, "", t0 + Duration::from_secs(3));
        let text = String::from_utf8(sink.0.lock().unwrap().clone()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2, "{text}");
        assert!(lines[0].starts_with("bench [") && lines[0].ends_with("]: cpu"));
        assert!(lines[1].ends_with("]: host"), "{text}");

        let sink = Sink::default();
        let p = Progress::to_writer("reproduce", Box::new(sink.clone())).with_tenths();
        p.stage_at("lockstep", 0, 40, "runs", t0);
        for d in 0..=40 {
            p.update_at(d, t0 + Duration::from_secs(d));
        }
        let text = String::from_utf8(sink.0.lock().unwrap().clone()).unwrap();
        assert_eq!(text.lines().count(), 11, "{text}");
        assert!(text.contains("reproduce: lockstep: 4/40 runs · 4.0 s · 1.00 runs/s · ETA 36.0 s"));
    }

    #[test]
    fn the_flight_hook_counts_the_drones_of_every_batch_of_a_stage() {
        let p = Progress::to_writer("bench", Box::new(Sink::default()));
        p.stage("cpu", 0, 30, "drones");
        let hook = p.flight_hook();
        for _ in 0..3 {
            let flown = hook.batch(10);
            for n in [4, 6] {
                flown.add(n);
            }
        }
        assert_eq!(lock(&p.state).done, 30);
    }
}
