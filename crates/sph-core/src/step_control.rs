//! The step policy: the length of the next step, what follows a step that failed, and
//! what the compression a step leaves means for the steps after it.
//!
//! Pure arithmetic on times and step lengths (seconds) and mean compressions
//! (`mean(max(rho - rho0, 0)) / rho0`, 0.1 is 10%). The driver takes the steps, measures
//! them and does what the [`StepController`] says. Its rules, each in one place here (the
//! account for users is [`Limits::max_step_halvings`](crate::Limits::max_step_halvings)):
//!
//! 1. A step that fails within itself is taken again as two halves
//!    ([`StepController::on_failure`]), down to `max_step_halvings` halvings.
//! 2. So is a step that leaves a mean compression above `halve_above`
//!    ([`StepController::after_step`]).
//! 3. A step whose compression, grown once more as it grew, would pass `halve_above`
//!    starts the same shorter steps without failing first (`after_step`).
//! 4. The steps after a halving keep the shorter length for two full steps' time
//!    ([`Hold`], [`StepController::plan`]).
//! 5. A hold lasts beyond that while the compression is above half of `halve_above`, for
//!    six full steps' time at most.

use std::cmp::Ordering;

use crate::error::{BlowUpReason, Result, SphError};
use crate::math::Real;

/// The relative slack of [`time_reached`].
const TIME_SLACK: Real = 1e-12;

/// Full steps' time a hold may last beyond its `until` while the compression stays above
/// half of `halve_above` (see [`Hold`]).
const MAX_HOLD_EXTENSION_STEPS: Real = 6.0;

/// Whether the simulated time `time` has reached `end` (both in seconds), within a
/// relative slack of 1e-12: ten steps of 0.1 s add up to slightly less than 1 s, and a
/// run to 1 s must not take an eleventh. A NaN on either side counts as reached, so a
/// loop that steps until `end` stops.
///
/// ```
/// let mut t = 0.0;
/// let mut steps = 0;
/// while !sph_core::time_reached(t, 1.0) {
///     t += 0.1;
///     steps += 1;
/// }
/// assert!(t < 1.0);
/// assert_eq!(steps, 10);
/// ```
pub fn time_reached(time: Real, end: Real) -> bool {
    time.partial_cmp(&(end * (1.0 - TIME_SLACK))) != Some(Ordering::Less)
}

/// A step's length and how it came from the full step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The length, seconds.
    pub dt: Real,
    /// How many times the full step was halved to give it (0: the full step).
    pub halvings: u32,
}

impl Step {
    /// The full step of `dt` seconds.
    pub fn full(dt: Real) -> Self {
        Self { dt, halvings: 0 }
    }

    /// Half of it, one halving deeper.
    fn half(self) -> Self {
        Self {
            dt: 0.5 * self.dt,
            halvings: self.halvings + 1,
        }
    }
}

/// After a step is halved, or when the compression's growth foretells that the next
/// one would be, the steps that follow keep the halved length until the simulated time
/// passes `until` (two full steps on) and the compression they leave is at most half of
/// [`Limits::halve_above`](crate::Limits::halve_above), or six full steps more have
/// passed; then the full step is tried again.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Hold {
    /// The step length held, seconds.
    pub dt: Real,
    /// Its halvings of the full step.
    pub halvings: u32,
    /// Simulated time until which it holds at least, seconds.
    pub until: Real,
    /// The mean compression the last step left (0.1 is 10%): the hold lasts past
    /// `until` while it is above half of [`Limits::halve_above`](crate::Limits::halve_above).
    #[serde(default)]
    pub compression: Real,
}

impl Hold {
    /// The hold at half of `step`, from `time` (seconds) for two full steps;
    /// `compression` is the last one measured.
    fn halving(step: Step, time: Real, compression: Real) -> Self {
        let half = step.half();
        let mut h = Self {
            dt: half.dt,
            halvings: half.halvings,
            until: time,
            compression,
        };
        h.until += 2.0 * h.full_step();
        h
    }

    /// The full step it is a fraction of, seconds.
    fn full_step(&self) -> Real {
        self.dt * Real::from(1u32 << self.halvings)
    }

    /// Whether it still holds at `time` (seconds) with the bound `halve_above`.
    fn holds_at(&self, time: Real, halve_above: Real) -> bool {
        // A fluid that settles above half the bound still returns to full steps.
        let extended = self.until + MAX_HOLD_EXTENSION_STEPS * self.full_step();
        let compressed = self.compression > 0.5 * halve_above && !time_reached(time, extended);
        !time_reached(time, self.until) || compressed
    }
}

/// How a step's error bears on the policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    /// The step failed within itself (a pressure solve that did not converge, a speed
    /// beyond the bound, a non-finite value): a shorter step may avoid it.
    WithinStep,
    /// Anything else (a compression beyond the bound at the start of the step, which the
    /// previous step left; a wall's refusal; no room for more particles): a shorter step
    /// cannot undo it.
    Other,
}

impl Failure {
    /// The kind of `e`.
    pub fn of(e: &SphError) -> Self {
        match e {
            SphError::NotConverged { .. } => Self::WithinStep,
            SphError::BlowUp { reason, .. } if !matches!(reason, BlowUpReason::DensityError { .. }) => {
                Self::WithinStep
            }
            _ => Self::Other,
        }
    }
}

/// What the driver does after a step failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Recovery {
    /// Put the state back as it was at the start of the step and plan again: the
    /// step's two halves are queued.
    Retry,
    /// Return the step's error: the run stops.
    Stop,
}

/// What the driver does with a step that succeeded, once its result is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Keep it.
    Keep,
    /// Throw it away as if it had failed: put the state back as it was at its start and
    /// plan again; its two halves are queued.
    Redo,
}

/// The step policy's bounds and its state between steps.
#[derive(Clone, Debug, PartialEq)]
pub struct StepController {
    /// How many times a step may be halved (0: never).
    max_halvings: u32,
    /// The mean compression a step may leave (0.1 is 10%).
    halve_above: Real,
    /// Steps queued in place of a failed one, the next last.
    pending: Vec<Step>,
    /// The shorter steps that follow a halving.
    hold: Option<Hold>,
}

impl StepController {
    /// A controller that halves a step at most `max_halvings` times, and halves one that
    /// leaves a mean compression above `halve_above` (0.1 is 10%).
    pub fn new(max_halvings: u32, halve_above: Real) -> Self {
        Self {
            max_halvings,
            halve_above,
            pending: Vec::new(),
            hold: None,
        }
    }

    /// Whether steps may be halved at all: the driver then keeps each step's start to
    /// go back to, and measures each step's result for [`after_step`](Self::after_step).
    pub fn enabled(&self) -> bool {
        self.max_halvings > 0
    }

    /// The step to take from `time` (seconds): a queued half of a failed step, else the
    /// held length while a hold lasts; `None` leaves the length to the time-step setting,
    /// as a full step. A hold that has ended is dropped.
    pub fn plan(&mut self, time: Real) -> Option<Step> {
        if let Some(s) = self.pending.pop() {
            return Some(s);
        }
        let h = self.hold?;
        if h.holds_at(time, self.halve_above) {
            Some(Step {
                dt: h.dt,
                halvings: h.halvings,
            })
        } else {
            self.hold = None;
            None
        }
    }

    /// Reacts to `step`, taken from `start` (seconds), failing with `failure`: a failure
    /// within the step is retried in halves while `step` may be halved once more.
    pub fn on_failure(&mut self, step: Step, start: Real, failure: Failure) -> Recovery {
        if failure == Failure::WithinStep && self.may_halve(step) {
            self.halve(step, start);
            Recovery::Retry
        } else {
            Recovery::Stop
        }
    }

    /// Reacts to `step`, taken from `start` to `end` (seconds), having succeeded: the
    /// mean compression was `before` at its start and is `after` at its end.
    pub fn after_step(&mut self, step: Step, start: Real, end: Real, before: Real, after: Real) -> Verdict {
        let may_halve = self.may_halve(step);
        // A compression the solve did not foresee (layers stacked on a wall at impact) is
        // undone by halving the step, since the next step would start from it.
        if after > self.halve_above && may_halve {
            self.halve(step, start);
            return Verdict::Redo;
        }
        if let Some(h) = &mut self.hold {
            h.compression = after;
        }
        // The next step of this length, if the compression grows as in this one, would
        // be halved after it: take it at half length now instead (a failed step costs a
        // whole step's work).
        if may_halve && after + (after - before).max(0.0) > self.halve_above {
            self.hold = Some(Hold::halving(step, end, after));
        }
        Verdict::Keep
    }

    /// The state a snapshot keeps: the queued steps as (length in seconds, halvings),
    /// the next last, and the hold.
    pub fn state(&self) -> (Vec<(Real, u32)>, Option<Hold>) {
        let pending = self.pending.iter().map(|s| (s.dt, s.halvings)).collect();
        (pending, self.hold)
    }

    /// Checks a snapshot's state, as [`state`](Self::state) gives it.
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`] for a hold or a queued step whose length is not
    /// finite and positive, a hold that ends at no finite time, or a hold compression
    /// that is not finite and non-negative.
    pub fn check_state(pending: &[(Real, u32)], hold: Option<Hold>) -> Result<()> {
        let bad = |name, value: Real, reason| SphError::InvalidParameter { name, value, reason };
        if let Some(h) = hold {
            if !(h.dt.is_finite() && h.dt > 0.0 && h.until.is_finite()) {
                return Err(bad("snapshot hold", h.dt, "must be a finite, positive step"));
            }
            if !(h.compression.is_finite() && h.compression >= 0.0) {
                return Err(bad(
                    "snapshot hold compression",
                    h.compression,
                    "must be finite and non-negative",
                ));
            }
        }
        if let Some((dt, _)) = pending.iter().find(|(dt, _)| !(dt.is_finite() && *dt > 0.0)) {
            return Err(bad("snapshot pending step", *dt, "must be finite and positive"));
        }
        Ok(())
    }

    /// Replaces the state with a snapshot's, checked by [`check_state`](Self::check_state).
    pub fn set_state(&mut self, pending: Vec<(Real, u32)>, hold: Option<Hold>) {
        self.pending = pending
            .into_iter()
            .map(|(dt, halvings)| Step { dt, halvings })
            .collect();
        self.hold = hold;
    }

    /// Whether `step` may be halved once more.
    fn may_halve(&self, step: Step) -> bool {
        step.halvings < self.max_halvings
    }

    /// Queues the two halves of `step`, taken from `start` (seconds), and holds the
    /// halved length after them.
    fn halve(&mut self, step: Step, start: Real) {
        self.pending.push(step.half());
        self.pending.push(step.half());
        // A failure seldom comes alone (an impact lasts several steps), and each failed
        // full step is work thrown away.
        self.hold = Some(Hold::halving(step, start, 0.0));
    }
}

#[cfg(test)]
mod tests {
    use rstest::rstest;

    use super::*;

    const BOUND: Real = 0.1;

    fn controller() -> StepController {
        StepController::new(2, BOUND)
    }

    #[rstest]
    #[case::before(0.999, 1.0, false)]
    #[case::at(1.0, 1.0, true)]
    #[case::past(1.001, 1.0, true)]
    #[case::within_the_slack(1.0 - 1e-13, 1.0, true)]
    #[case::just_beyond_the_slack(1.0 - 1e-11, 1.0, false)]
    #[case::zero(0.0, 0.0, true)]
    #[case::nan_time(Real::NAN, 1.0, true)]
    #[case::nan_end(0.0, Real::NAN, true)]
    fn time_is_reached_within_a_relative_slack(#[case] time: Real, #[case] end: Real, #[case] reached: bool) {
        assert_eq!(time_reached(time, end), reached);
    }

    #[test]
    fn steps_that_fall_short_by_rounding_still_reach_the_end() {
        let mut t: Real = 0.0;
        let mut n = 0;
        while !time_reached(t, 1.0) {
            t += 0.1;
            n += 1;
        }
        assert_eq!(n, 10);
        assert!(t < 1.0, "the sum falls short of 1 s: {t}");
    }

    #[test]
    fn without_a_failure_every_step_is_free() {
        let mut c = controller();
        assert_eq!(c.plan(0.0), None);
        let v = c.after_step(Step::full(0.01), 0.0, 0.01, 0.0, 0.01);
        assert_eq!((v, c.plan(0.01)), (Verdict::Keep, None));
        assert_eq!(c.state(), (Vec::new(), None));
    }

    #[test]
    fn a_failure_within_the_step_is_retried_in_halves() {
        let mut c = controller();
        let full = Step::full(0.02);
        assert_eq!(c.on_failure(full, 1.0, Failure::WithinStep), Recovery::Retry);
        let half = Step {
            dt: 0.01,
            halvings: 1,
        };
        let (pending, hold) = c.state();
        assert_eq!(pending, vec![(0.01, 1), (0.01, 1)]);
        let hold = hold.unwrap();
        assert_eq!((hold.dt, hold.halvings, hold.compression), (0.01, 1, 0.0));
        assert_eq!(hold.until, 1.0 + 2.0 * 0.02);
        // The first half fails too: its halves come before the second half.
        assert_eq!(c.plan(1.0), Some(half));
        assert_eq!(c.on_failure(half, 1.0, Failure::WithinStep), Recovery::Retry);
        let quarter = Step {
            dt: 0.005,
            halvings: 2,
        };
        assert_eq!(c.plan(1.0), Some(quarter));
        assert_eq!(c.plan(1.005), Some(quarter));
        assert_eq!(c.plan(1.01), Some(half));
        // A quarter may not be halved again with two halvings allowed.
        assert_eq!(c.on_failure(quarter, 1.0, Failure::WithinStep), Recovery::Stop);
    }

    #[rstest]
    #[case::other_failure(Step::full(0.02), Failure::Other)]
    #[case::no_halvings_left(Step { dt: 0.005, halvings: 2 }, Failure::WithinStep)]
    fn a_failure_that_a_shorter_step_cannot_help_stops_the_run(#[case] step: Step, #[case] failure: Failure) {
        let mut c = controller();
        assert_eq!(c.on_failure(step, 0.0, failure), Recovery::Stop);
        assert_eq!(c, controller(), "nothing queued, nothing held");
    }

    #[test]
    fn no_halvings_allowed_stops_at_the_first_failure() {
        let mut c = StepController::new(0, BOUND);
        assert!(!c.enabled());
        assert_eq!(
            c.on_failure(Step::full(0.01), 0.0, Failure::WithinStep),
            Recovery::Stop
        );
    }

    #[rstest]
    #[case::above_the_bound(0.0, 0.11, Verdict::Redo)]
    #[case::at_the_bound(0.0, 0.1, Verdict::Keep)]
    fn a_step_that_leaves_too_much_compression_is_redone(
        #[case] before: Real,
        #[case] after: Real,
        #[case] verdict: Verdict,
    ) {
        let mut c = controller();
        assert_eq!(c.after_step(Step::full(0.02), 0.5, 0.52, before, after), verdict);
        if verdict == Verdict::Redo {
            let (pending, hold) = c.state();
            assert_eq!(pending, vec![(0.01, 1), (0.01, 1)]);
            assert_eq!(
                hold.unwrap().until,
                0.5 + 2.0 * 0.02,
                "held from the step's start"
            );
        }
    }

    #[test]
    fn a_compressed_step_with_no_halvings_left_is_kept() {
        let mut c = controller();
        let quarter = Step {
            dt: 0.005,
            halvings: 2,
        };
        assert_eq!(c.after_step(quarter, 0.0, 0.005, 0.0, 0.5), Verdict::Keep);
        assert_eq!(c.state(), (Vec::new(), None));
    }

    /// The compression left, grown once more by the step's growth, against the bound.
    #[rstest]
    #[case::growth_would_pass(0.04, 0.08, true)]
    #[case::growth_would_reach(0.05, 0.075, false)]
    #[case::shrinking(0.09, 0.08, false)]
    #[case::shrinking_but_high(0.2, 0.1, false)]
    fn a_growing_compression_holds_half_steps_before_a_failure(
        #[case] before: Real,
        #[case] after: Real,
        #[case] foretold: bool,
    ) {
        let mut c = controller();
        assert_eq!(
            c.after_step(Step::full(0.02), 0.5, 0.52, before, after),
            Verdict::Keep
        );
        let (pending, hold) = c.state();
        assert!(pending.is_empty());
        if foretold {
            let expected = Hold {
                dt: 0.01,
                halvings: 1,
                until: 0.52 + 2.0 * 0.02,
                compression: after,
            };
            assert_eq!(hold, Some(expected), "held from the step's end");
            assert_eq!(c.plan(0.52).map(|s| s.dt), Some(0.01));
        } else {
            assert_eq!(hold, None);
        }
    }

    #[test]
    fn a_foretold_hold_is_not_deepened_beyond_the_limit() {
        let mut c = controller();
        let quarter = Step {
            dt: 0.005,
            halvings: 2,
        };
        assert_eq!(c.after_step(quarter, 0.0, 0.005, 0.05, 0.09), Verdict::Keep);
        assert_eq!(c.state().1, None);
    }

    /// A hold from 0 s of half of a 0.02 s step: until 0.04 s, and to 0.16 s at most
    /// while the compression stays above half the bound.
    #[rstest]
    #[case::before_its_end(0.03, 0.0, true)]
    #[case::at_its_end_relaxed(0.04, 0.05, false)]
    #[case::at_its_end_compressed(0.04, 0.051, true)]
    #[case::extended_compressed(0.159, 0.09, true)]
    #[case::past_the_extension(0.16, 0.09, false)]
    fn a_hold_lasts_two_full_steps_and_while_compressed(
        #[case] time: Real,
        #[case] compression: Real,
        #[case] holds: bool,
    ) {
        let mut c = controller();
        c.set_state(
            Vec::new(),
            Some(Hold::halving(Step::full(0.02), 0.0, compression)),
        );
        let expected = holds.then_some(Step {
            dt: 0.01,
            halvings: 1,
        });
        assert_eq!(c.plan(time), expected);
        assert_eq!(c.state().1.is_some(), holds, "an ended hold is dropped");
    }

    #[test]
    fn a_kept_step_updates_the_hold_compression() {
        let mut c = controller();
        c.set_state(Vec::new(), Some(Hold::halving(Step::full(0.02), 0.0, 0.0)));
        let half = c.plan(0.0).unwrap();
        assert_eq!(c.after_step(half, 0.0, 0.01, 0.03, 0.06), Verdict::Keep);
        assert_eq!(c.state().1.unwrap().compression, 0.06);
        // Compressed above half the bound, it holds past its end.
        assert_eq!(c.plan(0.05), Some(half));
    }

    #[test]
    fn the_halves_of_a_failed_step_make_it_up() {
        let mut c = controller();
        let mut time = 0.0;
        let mut failed = false;
        // The full step fails once; every half after it succeeds.
        while time < 0.02 {
            let step = c.plan(time).unwrap_or(Step::full(0.02));
            if !failed {
                failed = true;
                assert_eq!(c.on_failure(step, time, Failure::WithinStep), Recovery::Retry);
                continue;
            }
            let end = time + step.dt;
            assert_eq!(c.after_step(step, time, end, 0.0, 0.0), Verdict::Keep);
            assert_eq!(step.halvings, 1);
            time = end;
        }
        assert_eq!(time, 0.02);
    }

    fn blow_up(reason: BlowUpReason) -> SphError {
        SphError::BlowUp {
            step: 0,
            time: 0.0,
            dt: 1e-3,
            cfl: 1.0,
            particle: 0,
            reason,
        }
    }

    #[rstest]
    #[case::not_converged(
        SphError::NotConverged { step: 0, solve: "density", iterations: 100, residual: 1.0 },
        Failure::WithinStep
    )]
    #[case::non_finite(blow_up(BlowUpReason::NonFinite), Failure::WithinStep)]
    #[case::speed(blow_up(BlowUpReason::Speed { speed: 50.0, bound: 40.0 }), Failure::WithinStep)]
    #[case::compressed_at_the_start(
        blow_up(BlowUpReason::DensityError { error: 0.4, bound: 0.3 }),
        Failure::Other
    )]
    #[case::wall(SphError::Boundary("refused".into()), Failure::Other)]
    #[case::too_large(SphError::TooLarge { what: "particles", requested: 2, limit: 1 }, Failure::Other)]
    fn errors_within_a_step_may_be_halved(#[case] e: SphError, #[case] failure: Failure) {
        assert_eq!(Failure::of(&e), failure);
    }

    fn hold(dt: Real, until: Real, compression: Real) -> Option<Hold> {
        Some(Hold {
            dt,
            halvings: 1,
            until,
            compression,
        })
    }

    #[rstest]
    #[case::fine(vec![(0.01, 1)], hold(0.01, 1.0, 0.0), None)]
    #[case::zero_hold(vec![], hold(0.0, 1.0, 0.0), Some("snapshot hold"))]
    #[case::endless_hold(vec![], hold(0.01, Real::INFINITY, 0.0), Some("snapshot hold"))]
    #[case::nan_compression(vec![], hold(0.01, 1.0, Real::NAN), Some("snapshot hold compression"))]
    #[case::negative_compression(vec![], hold(0.01, 1.0, -0.1), Some("snapshot hold compression"))]
    #[case::negative_pending(vec![(0.01, 1), (-0.01, 1)], None, Some("snapshot pending step"))]
    fn a_snapshot_state_is_checked(
        #[case] pending: Vec<(Real, u32)>,
        #[case] hold: Option<Hold>,
        #[case] refused: Option<&str>,
    ) {
        let name = match StepController::check_state(&pending, hold) {
            Ok(()) => None,
            Err(SphError::InvalidParameter { name, .. }) => Some(name),
            Err(e) => panic!("{e}"),
        };
        assert_eq!(name, refused);
        if refused.is_none() {
            let mut c = controller();
            c.set_state(pending.clone(), hold);
            assert_eq!(c.state(), (pending, hold));
        }
    }
}
