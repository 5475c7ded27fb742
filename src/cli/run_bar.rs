//! `run`'s bar, on stderr when it is a terminal: the generations done of the run's, the
//! time elapsed, the drones flown per second and the time left, moving within a generation
//! that has flown for more than a second, per chunk the evaluator reports
//! ([`RunBar::flight_hook`]). It draws through the one writer ([`super::out::bar`]).
//!
//! The time left is the drones left over the rate so far: the generations to go times the
//! drones the last generation flew (before one is done, the batch in flight's), less what
//! the generation in flight has flown, and no more than the `max_evaluations` budget
//! leaves.

use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use super::progress::{duration, eta, si, Throttle, REDRAW_EVERY, TICK_EVERY};
use crate::session::FlightHook;

/// Bar steps per generation, so that the bar moves within one.
const STEPS: u64 = 1000;

/// How long a generation flies before the bar follows it.
const AFTER: Duration = Duration::from_secs(1);

/// Where a run is, for its bar.
#[derive(Debug)]
pub struct RunClock {
    began: Instant,
    /// The run's generations, and the budget of drone evaluations if it has one.
    generations: u64,
    max_evaluations: Option<u64>,
    /// The last generation complete (`None` before the initial population is).
    at: Option<u64>,
    /// Drones flown so far, in all (from the history).
    evaluations: u64,
    best: Option<f64>,
    /// Drones this process has flown: batches landed, and the one in flight's most.
    flown: u64,
    in_batch: u64,
    batch_total: u64,
    /// Drones flown in the generation in flight (batches landed), and in the last one.
    in_generation: u64,
    last_generation: Option<u64>,
    generation_began: Instant,
    throttle: Throttle,
}

impl RunClock {
    /// A run of `generations` (and a budget of `max_evaluations`), resumed at generation
    /// `at` if it is, starting at `now`.
    pub fn new(
        generations: u64,
        max_evaluations: Option<u64>,
        at: Option<u64>,
        now: Instant,
    ) -> RunClock {
        RunClock {
            began: now,
            generations,
            max_evaluations,
            at,
            evaluations: 0,
            best: None,
            flown: 0,
            in_batch: 0,
            batch_total: 0,
            in_generation: 0,
            last_generation: None,
            generation_began: now,
            throttle: Throttle::new(REDRAW_EVERY, AFTER),
        }
    }

    /// Generation `g` is complete, `evaluations` drones flown in all, its best `best`.
    pub fn generation(&mut self, g: u64, evaluations: u64, best: f64, now: Instant) {
        self.at = Some(g);
        self.evaluations = evaluations;
        self.best = Some(best);
        self.last_generation = Some(self.in_generation + self.in_batch);
        self.in_generation = 0;
        self.generation_began = now;
    }

    /// The evaluator says `done` of the `total` drones of its batch in flight have landed;
    /// whether the bar should follow now.
    pub fn flown(&mut self, done: u64, total: u64, now: Instant) -> bool {
        self.in_batch = self.in_batch.max(done);
        self.batch_total = total;
        if done == total {
            self.flown += total;
            self.in_generation += total;
            self.in_batch = 0;
        }
        self.throttle.ready(self.generation_began, now)
    }

    /// Drones flown by this process so far.
    pub fn drones(&self) -> u64 {
        self.flown + self.in_batch
    }

    /// Generations to fly after the last complete one (the initial population counts as
    /// one before it is complete).
    fn to_go(&self) -> u64 {
        match self.at {
            None => self.generations + 1,
            Some(g) => self.generations.saturating_sub(g),
        }
    }

    /// The drones the run has left to fly, if they can be told yet.
    pub fn drones_left(&self) -> Option<u64> {
        let per = self
            .last_generation
            .or((self.batch_total > 0).then_some(self.batch_total))?;
        let in_flight = self.in_generation + self.in_batch;
        let mut left = (self.to_go() * per).saturating_sub(in_flight);
        if let Some(m) = self.max_evaluations {
            left = left.min(m.saturating_sub(self.evaluations + in_flight));
        }
        Some(left)
    }

    /// The bar's position: generations done, and the part of the one in flight flown, in
    /// [`STEPS`] per generation; and its length.
    pub fn position(&self) -> (u64, u64) {
        let len = (self.generations + 1) * STEPS;
        let done = match self.at {
            None => 0,
            Some(g) => (g + 1) * STEPS,
        };
        let per = self.last_generation.unwrap_or(self.batch_total).max(1);
        let part = ((self.in_generation + self.in_batch) * STEPS / per).min(STEPS - 1);
        ((done + part).min(len), len)
    }

    /// `3/10 generations · 12.3 s · 1.63 k drones/s · ETA 42.0 s · best 12.34` at `now`.
    pub fn text(&self, now: Instant) -> String {
        let elapsed = now.saturating_duration_since(self.began);
        let drones = self.drones();
        let mut s = match self.at {
            None => format!("0/{} generations (initial population)", self.generations),
            Some(g) => format!("{g}/{} generations", self.generations),
        };
        s += &format!(" · {}", duration(elapsed));
        let secs = elapsed.as_secs_f64();
        if drones > 0 && secs > 0.0 {
            s += &format!(" · {} drones/s", si(drones as f64 / secs));
        }
        let left = self
            .drones_left()
            .and_then(|l| eta(drones as f64, (drones + l) as f64, elapsed));
        s += &format!(" · ETA {}", left.map_or("?".into(), duration));
        if let Some(b) = self.best {
            s += &format!(" · best {b:.2}");
        }
        s
    }
}

/// `run`'s bar: a [`RunClock`] drawn by indicatif, redrawn twice a second while nothing
/// moves.
#[derive(Clone)]
pub struct RunBar {
    clock: Arc<Mutex<RunClock>>,
    bar: indicatif::ProgressBar,
}

impl RunBar {
    /// A bar that shows nothing until [`RunBar::start`].
    pub fn new() -> RunBar {
        RunBar {
            clock: Arc::new(Mutex::new(RunClock::new(0, None, None, Instant::now()))),
            bar: indicatif::ProgressBar::hidden(),
        }
    }

    /// Shows the bar on stderr for a run of `generations` (budget `max_evaluations`),
    /// resumed at `at` if it is.
    pub fn start(&mut self, generations: u64, max_evaluations: Option<u64>, at: Option<u64>) {
        *lock(&self.clock) = RunClock::new(generations, max_evaluations, at, Instant::now());
        let c = self.clock.clone();
        let style = indicatif::ProgressStyle::with_template("{bar:20} {clock}")
            .expect("a valid template")
            .with_key(
                "clock",
                move |_: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                    let text = lock(&c).text(Instant::now());
                    let _ = w.write_str(&text);
                },
            );
        let bar = super::out::bar(1);
        bar.set_style(style);
        self.bar = bar;
        self.redraw();
        self.bar.enable_steady_tick(TICK_EVERY);
    }

    /// Generation `g` is complete.
    pub fn generation(&self, g: u64, evaluations: u64, best: f64) {
        lock(&self.clock).generation(g, evaluations, best, Instant::now());
        self.redraw();
    }

    /// Moves the bar within a generation as the evaluator flies it.
    pub fn flight_hook(&self) -> FlightHook {
        let b = self.clone();
        FlightHook::new(move |done, total| {
            let go = lock(&b.clock).flown(done, total, Instant::now());
            if go {
                b.redraw();
            }
        })
    }

    /// Runs `f` with the bar off the terminal.
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        self.bar.suspend(f)
    }

    /// Takes the bar off the terminal.
    pub fn clear(&self) {
        self.bar.finish_and_clear();
    }

    fn redraw(&self) {
        // The bar draws through the clock, so the clock is unlocked first.
        let (pos, len) = lock(&self.clock).position();
        self.bar.set_length(len);
        self.bar.set_position(pos);
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_clock_counts_drones_and_estimates_what_is_left() {
        let t0 = Instant::now();
        let at = |s: f64| t0 + Duration::from_secs_f64(s);
        let mut c = RunClock::new(4, None, None, t0);
        assert_eq!(c.drones_left(), None);
        assert!(c.text(at(0.5)).ends_with("ETA ?"), "{}", c.text(at(0.5)));
        // The initial population: 100 drones in two chunks, in 2 s.
        assert!(!c.flown(50, 100, at(0.9)), "too early in the generation");
        assert_eq!(c.drones_left(), Some(450));
        assert!(c.flown(100, 100, at(2.0)));
        c.generation(0, 100, 9.5, at(2.0));
        assert_eq!(c.position(), (1000, 5000));
        assert_eq!(c.drones_left(), Some(400));
        assert_eq!(
            c.text(at(2.0)),
            "0/4 generations · 2.0 s · 50.0 drones/s · ETA 8.0 s · best 9.50"
        );
        // Generation 1, half flown.
        assert!(!c.flown(50, 100, at(2.5)));
        assert_eq!(c.position(), (1500, 5000));
        assert_eq!(c.drones_left(), Some(350));
        // A budget of 180 drones leaves 30 once 150 are flown.
        let mut b = RunClock::new(4, Some(180), None, t0);
        b.flown(100, 100, at(1.0));
        b.generation(0, 100, 1.0, at(1.0));
        b.flown(50, 100, at(1.5));
        assert_eq!(b.drones_left(), Some(30));
        // A resumed run at its last generation has nothing left.
        let mut r = RunClock::new(4, None, Some(4), t0);
        r.flown(10, 10, at(1.0));
        assert_eq!(r.drones_left(), Some(0));
    }
}
