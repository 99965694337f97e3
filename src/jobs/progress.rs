//! Progress of a job: a bar with count, rate and ETA on a terminal; plain lines
//! (`frame 120/900, 410 frames/s, eta 1.9 s`) where the output is a log, such as a
//! Slurm job's; or nothing.
//!
//! Lines come every tenth of the shard's frames and at least every
//! [`LINE_INTERVAL`], so a log gets about ten lines a job however long it is, and a
//! sign of life at least that often. The rate counts the frames rendered by this
//! run, not those found done.
//!
//! [`bar`] is the one progress bar of the program: jobs, `sweep` and `regress` show it.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// The longest gap between two progress lines.
pub const LINE_INTERVAL: Duration = Duration::from_secs(10);

enum Kind {
    Quiet,
    Bar(indicatif::ProgressBar),
    Lines(Box<dyn Write + Send>),
}

/// Where progress goes; see the module docs.
pub struct Progress {
    kind: Kind,
    total: u64,
    done: u64,
    present: u64,
    started: Instant,
    last_line: Instant,
    next_line_at: u64,
}

impl Progress {
    fn new(kind: Kind) -> Progress {
        let now = Instant::now();
        Progress { kind, total: 0, done: 0, present: 0, started: now, last_line: now, next_line_at: 0 }
    }

    /// No progress output.
    pub fn quiet() -> Progress {
        Progress::new(Kind::Quiet)
    }

    /// Plain lines written to `out`.
    pub fn lines(out: Box<dyn Write + Send>) -> Progress {
        Progress::new(Kind::Lines(out))
    }

    /// A bar on stderr if it is a terminal, plain lines on stderr otherwise, or
    /// nothing when `quiet`.
    pub fn to_stderr(quiet: bool) -> Progress {
        if quiet {
            Progress::quiet()
        } else if std::io::stderr().is_terminal() {
            Progress::new(Kind::Bar(bar(0, "frames")))
        } else {
            Progress::lines(Box::new(std::io::stderr()))
        }
    }

    /// The shard has `total` frames, of which `present` are done already.
    pub(crate) fn start(&mut self, total: u64, present: u64) {
        (self.total, self.done, self.present) = (total, present, present);
        self.started = Instant::now();
        self.last_line = self.started;
        self.next_line_at = present + self.step();
        if let Kind::Bar(bar) = &self.kind {
            bar.set_length(total);
            bar.set_position(present);
            bar.reset_eta();
        }
    }

    fn step(&self) -> u64 {
        (self.total / 10).max(1)
    }

    /// One more frame written.
    pub(crate) fn advance(&mut self) {
        self.done += 1;
        match &mut self.kind {
            Kind::Quiet => {}
            Kind::Bar(bar) => bar.set_position(self.done),
            Kind::Lines(out) => {
                let now = Instant::now();
                if self.done < self.total && (self.done >= self.next_line_at || now - self.last_line >= LINE_INTERVAL) {
                    let written = self.done - self.present;
                    let line = line(self.done, self.total, written, now - self.started);
                    let _ = writeln!(out, "{line}");
                    self.last_line = now;
                    self.next_line_at = self.done + self.step();
                }
            }
        }
    }

    /// Clears the bar.
    pub(crate) fn finish(&mut self) {
        if let Kind::Bar(bar) = &self.kind {
            bar.finish_and_clear();
        }
    }

    /// Runs `f` with the bar out of the way (for a message).
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        match &self.kind {
            Kind::Bar(bar) => bar.suspend(f),
            _ => f(),
        }
    }
}

/// A progress bar of `len` steps on stderr, `{bar} 12/40 UNIT, 3.1/s, eta 9s MESSAGE`,
/// or a hidden one (it draws nothing) when stderr is not a terminal.
pub fn bar(len: u64, unit: &str) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    indicatif::ProgressBar::new(len).with_style(bar_style(unit))
}

fn bar_style(unit: &str) -> indicatif::ProgressStyle {
    let template = format!("{{bar:40}} {{pos}}/{{len}} {unit}, {{rate}}/s, eta {{eta}} {{wide_msg}}");
    indicatif::ProgressStyle::with_template(&template).expect("a valid progress template").with_key(
        "rate",
        |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = w.write_str(&rate_text(state.per_sec()));
        },
    )
}

/// `frame 120/900, 410 frames/s, eta 1.9 s`: `done` of `total`, `written` of them in
/// `elapsed`.
pub fn line(done: u64, total: u64, written: u64, elapsed: Duration) -> String {
    let rate = rate(written, elapsed);
    let eta = if rate > 0.0 { duration((total - done) as f64 / rate) } else { "unknown".into() };
    format!("frame {done}/{total}, {} frames/s, eta {eta}", rate_text(rate))
}

/// A rate in words with three significant digits (`1234`, `295`, `13.3`, `0.194`),
/// so a slow job does not read as 0 per second; `0` only when nothing was done.
pub fn rate_text(per_second: f64) -> String {
    if !per_second.is_finite() || per_second <= 0.0 {
        return "0".into();
    }
    let decimals = (2 - per_second.log10().floor() as i32).clamp(0, 6) as usize;
    format!("{per_second:.decimals$}")
}

/// Frames per second (0 before any time has passed).
pub fn rate(frames: u64, elapsed: Duration) -> f64 {
    let s = elapsed.as_secs_f64();
    if s > 0.0 {
        frames as f64 / s
    } else {
        0.0
    }
}

/// `1.9 s`, `4 min 05 s`, `2 h 10 min`.
pub fn duration(seconds: f64) -> String {
    let s = seconds.max(0.0);
    if s < 60.0 {
        format!("{s:.1} s")
    } else if s < 3600.0 {
        format!("{} min {:02} s", (s / 60.0) as u64, s as u64 % 60)
    } else {
        format!("{} h {:02} min", (s / 3600.0) as u64, (s as u64 % 3600) / 60)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// A writer the test can read back.
    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);

    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().write(b)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_line_gives_count_rate_and_eta() {
        assert_eq!(line(120, 900, 120, Duration::from_millis(250)), "frame 120/900, 480 frames/s, eta 1.6 s");
        assert_eq!(line(0, 10, 0, Duration::ZERO), "frame 0/10, 0 frames/s, eta unknown");
        // Measured: 3 frames of a 4096² scene in 15.49 s read "0 frames/s" before.
        assert_eq!(line(1, 3, 1, Duration::from_secs_f64(5.16)), "frame 1/3, 0.194 frames/s, eta 10.3 s");
        let rates = [1234.4, 295.2, 13.3133, 1.0, 0.194, 0.0];
        assert_eq!(rates.map(rate_text), ["1234", "295", "13.3", "1.00", "0.194", "0"]);
        assert_eq!([duration(1.94), duration(245.0), duration(7800.0)], ["1.9 s", "4 min 05 s", "2 h 10 min"]);
    }

    /// A terminal that keeps every line drawn on it.
    #[derive(Clone, Debug, Default)]
    struct Screen(Arc<Mutex<Vec<String>>>);

    impl indicatif::TermLike for Screen {
        fn width(&self) -> u16 {
            100
        }
        fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn write_line(&self, s: &str) -> std::io::Result<()> {
            self.write_str(s)
        }
        fn write_str(&self, s: &str) -> std::io::Result<()> {
            self.0.lock().unwrap().push(s.to_owned());
            Ok(())
        }
        fn clear_line(&self) -> std::io::Result<()> {
            Ok(())
        }
        fn flush(&self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn the_bar_counts_in_the_unit_it_is_given_with_rate_eta_and_message() {
        for unit in ["frames", "points", "scenes"] {
            let screen = Screen::default();
            let target = indicatif::ProgressDrawTarget::term_like(Box::new(screen.clone()));
            let bar = indicatif::ProgressBar::with_draw_target(Some(40), target).with_style(bar_style(unit));
            bar.set_message("plane-flat");
            bar.set_position(12);
            bar.force_draw();
            let drawn = screen.0.lock().unwrap().clone();
            let line = drawn.iter().find(|l| l.contains("12/40")).unwrap_or_else(|| panic!("{drawn:?}"));
            let after_bar = line.trim_start_matches(|c: char| !c.is_ascii_digit());
            assert!(after_bar.starts_with(&format!("12/40 {unit}, ")), "{line:?}");
            assert!(line.contains("/s, eta ") && line.trim_end().ends_with("plane-flat"), "{line:?}");
            // The rate has three significant digits, not indicatif's `13.3133/s`.
            let rate = line.split(&format!("{unit}, ")).nth(1).unwrap().split("/s").next().unwrap();
            assert_eq!(rate, rate_text(rate.parse().unwrap()), "{line:?}");
        }
    }

    #[test]
    fn plain_lines_come_every_tenth_of_the_frames_and_not_at_the_end() {
        let out = Shared::default();
        let mut p = Progress::lines(Box::new(out.clone()));
        p.start(50, 5);
        for _ in 5..50 {
            p.advance();
        }
        p.finish();
        let text = String::from_utf8(out.0.lock().unwrap().clone()).unwrap();
        let counts: Vec<&str> = text.lines().map(|l| l.split(',').next().unwrap()).collect();
        assert_eq!(
            counts,
            [
                "frame 10/50",
                "frame 15/50",
                "frame 20/50",
                "frame 25/50",
                "frame 30/50",
                "frame 35/50",
                "frame 40/50",
                "frame 45/50"
            ]
        );
        assert!(text.lines().all(|l| l.contains(" frames/s, eta ")), "{text}");
    }
}
