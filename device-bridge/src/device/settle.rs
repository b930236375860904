//! When the screen has settled after an action: the pause schedule between captures and the
//! judgement of two consecutive captures, kept free of I/O so it is tested on pixels.
//!
//! The first capture is taken as soon as the action returns; then the bridge pauses
//! [`FIRST_PAUSE_MS`], growing each pause by half while the screen keeps changing, up to the
//! request's `interval_ms`. Two consecutive captures settle the screen when they agree on
//! the region that matters:
//!
//! - the status bar (the top rows [`mobileuse_perception::default_status_bar_px`] gives) is
//!   never compared: its clock and icons change on their own;
//! - a change confined to a caret-shaped box (a few pixels wide, a line of text tall) is a
//!   blinking caret, or a glyph that has already arrived: the later capture shows it either
//!   way, so nothing is gained by waiting;
//! - a change confined to a small box (a spinner's size) that keeps changing in the same
//!   place, in two or more comparisons in a row spanning [`SPINNER_PROOF_MS`], is a spinner, ignored when [`SpinnerPolicy::Ignore`]
//!   (the default); a small real animation, such as a switch's knob moving, ends sooner
//!   and so is waited for;
//! - any other change (a transition, a new screen, a list scrolling) is waited for, and once
//!   the screen has moved, agreeing captures settle it only when they span
//!   [`STILL_PROOF_MS`] (a screen that never moved settles on the first agreeing pair).
//!
//! Invariant: the frame returned is always the last capture, so ignoring a region decides
//! only when to stop, never what the frame shows.

use serde::{Deserialize, Serialize};

use crate::capture::Pixels;

/// The first pause after the capture taken right after the action.
pub const FIRST_PAUSE_MS: u32 = 30;
/// How long a small box must keep changing in one place to count as a spinner.
pub const SPINNER_PROOF_MS: u32 = 300;
/// Once the screen has moved, how long captures must agree before it counts as settled:
/// longer than a slow animation's step (simphone's spinner steps every 100 ms; a phone
/// redraws what moves every 16 ms).
pub const STILL_PROOF_MS: u32 = 120;

/// What the settle does about a spinner (a small box that keeps changing).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum SpinnerPolicy {
    /// Once proven a spinner, the screen counts as settled around it.
    #[default]
    Ignore,
    /// Wait for it to stop, up to the cap (for apps whose spinner ends soon).
    Wait,
}

/// The pause before the capture after one that took `previous_ms`: half as long again,
/// at most `longest_ms` (and at least 1 ms). (Pauses kept at 30 ms for the first second
/// ended a 300 ms transition's settle ~40 ms sooner, but the extra captures, 10 MB each
/// through the adb server, halved the scale bench's throughput at 50 phones.)
pub fn next_pause_ms(previous_ms: u32, longest_ms: u32) -> u32 {
    let longest = longest_ms.max(1);
    if previous_ms == 0 {
        return FIRST_PAUSE_MS.min(longest);
    }
    previous_ms
        .saturating_add(previous_ms.div_ceil(2))
        .min(longest)
}

/// A box of changed pixels, `x2` and `y2` exclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChangeBox {
    pub x1: u32,
    pub y1: u32,
    pub x2: u32,
    pub y2: u32,
}

impl ChangeBox {
    pub fn width(&self) -> u32 {
        self.x2 - self.x1
    }

    pub fn height(&self) -> u32 {
        self.y2 - self.y1
    }

    fn union(self, o: ChangeBox) -> ChangeBox {
        ChangeBox {
            x1: self.x1.min(o.x1),
            y1: self.y1.min(o.y1),
            x2: self.x2.max(o.x2),
            y2: self.y2.max(o.y2),
        }
    }
}

/// The box around every pixel that differs between `a` and `b` below the top
/// `skip_rows`; `None` when they agree there. Frames of different sizes differ everywhere.
pub fn changed_box(a: &Pixels, b: &Pixels, skip_rows: u32) -> Option<ChangeBox> {
    let (w, h) = (a.width, a.height);
    if (w, h) != (b.width, b.height) || a.rgba.len() != b.rgba.len() {
        return Some(ChangeBox {
            x1: 0,
            y1: 0,
            x2: w.max(b.width),
            y2: h.max(b.height),
        });
    }
    let stride = w as usize * 4;
    if stride == 0 {
        return None;
    }
    let mut found: Option<ChangeBox> = None;
    let rows_a = a.rgba.chunks_exact(stride).skip(skip_rows as usize);
    let rows_b = b.rgba.chunks_exact(stride).skip(skip_rows as usize);
    for (y, (ra, rb)) in (skip_rows..).zip(rows_a.zip(rows_b)) {
        if ra == rb {
            continue;
        }
        let pa = ra.chunks_exact(4);
        let pb = rb.chunks_exact(4);
        let first = pa
            .clone()
            .zip(pb.clone())
            .position(|(p, q)| p != q)
            .unwrap_or(0);
        let from_right = pa
            .rev()
            .zip(pb.rev())
            .position(|(p, q)| p != q)
            .unwrap_or(0);
        let last = w as usize - 1 - from_right;
        let row = ChangeBox {
            x1: first as u32,
            y1: y,
            x2: last as u32 + 1,
            y2: y + 1,
        };
        found = Some(found.map_or(row, |f| f.union(row)));
    }
    found
}

/// Why two consecutive captures count as settled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Agreement {
    /// Equal below the status bar.
    Equal,
    /// Only a caret-shaped box changed.
    Caret,
    /// Only a spinner changed.
    Spinner,
}

/// Judges consecutive captures of one settle; remembers where a small box keeps changing.
#[derive(Debug)]
pub struct Judge {
    spinner: SpinnerPolicy,
    flicker: Option<Flicker>,
    /// The screen was seen changing (beyond a caret) since the action.
    moved: bool,
    /// Since the screen moved, the earlier capture of the current run of agreeing ones.
    still_since_ms: Option<u32>,
}

/// A small box that changed in each comparison since `since_ms` (the earlier capture of
/// the first of them), `comparisons` times in a row.
#[derive(Debug, Clone, Copy)]
struct Flicker {
    region: ChangeBox,
    since_ms: u32,
    comparisons: u32,
}

impl Judge {
    pub fn new(spinner: SpinnerPolicy) -> Self {
        Self {
            spinner,
            flicker: None,
            moved: false,
            still_since_ms: None,
        }
    }

    /// Two captures that agree settle a screen that never moved at once; once it moved, the
    /// agreeing captures must span [`STILL_PROOF_MS`] (short pauses would otherwise catch
    /// a slow animation between two of its frames).
    fn still(&mut self, agreement: Agreement, from_ms: u32, at_ms: u32) -> Option<Agreement> {
        if !self.moved {
            return Some(agreement);
        }
        let since = *self.still_since_ms.get_or_insert(from_ms);
        (at_ms.saturating_sub(since) >= STILL_PROOF_MS).then_some(agreement)
    }

    fn moving(&mut self) {
        self.moved = true;
        self.still_since_ms = None;
    }

    /// Whether two consecutive captures of a `width` x `height` screen, taken `from_ms` and
    /// `at_ms` into the settle, whose difference is `change`, agree on the region that
    /// matters.
    pub fn agree(
        &mut self,
        change: Option<ChangeBox>,
        width: u32,
        height: u32,
        from_ms: u32,
        at_ms: u32,
    ) -> Option<Agreement> {
        let Some(change) = change else {
            return self.still(Agreement::Equal, from_ms, at_ms);
        };
        // A caret: a few pixels wide (1/80 of the width: 13 px of 1080), a line tall.
        if change.width() <= (width / 80).max(4) && change.height() <= (height / 20).max(8) {
            return self.still(Agreement::Caret, from_ms, at_ms);
        }
        self.moving();
        // A spinner's size: both sides at most 15% of the screen's width.
        let small_side = (width * 15 / 100).max(8);
        let small = |b: ChangeBox| b.width() <= small_side && b.height() <= small_side;
        if !small(change) {
            self.flicker = None;
            return None;
        }
        // The same place: the box around it and what changed before stays spinner-sized.
        let flicker = match self.flicker {
            Some(f) if small(f.region.union(change)) => Flicker {
                region: f.region.union(change),
                since_ms: f.since_ms,
                comparisons: f.comparisons + 1,
            },
            _ => Flicker {
                region: change,
                since_ms: from_ms,
                comparisons: 1,
            },
        };
        self.flicker = Some(flicker);
        let proven =
            flicker.comparisons >= 2 && at_ms.saturating_sub(flicker.since_ms) >= SPINNER_PROOF_MS;
        (proven && self.spinner == SpinnerPolicy::Ignore).then_some(Agreement::Spinner)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: u32 = 1080;
    const H: u32 = 2400;

    fn blank() -> Pixels {
        Pixels {
            width: 40,
            height: 30,
            rgba: vec![0; 40 * 30 * 4],
        }
    }

    fn boxed(x1: u32, y1: u32, x2: u32, y2: u32) -> Option<ChangeBox> {
        Some(ChangeBox { x1, y1, x2, y2 })
    }

    #[test]
    fn the_changed_box_bounds_every_changed_pixel_below_the_skipped_rows() {
        let a = blank();
        let mut b = blank();
        assert_eq!(changed_box(&a, &b, 2), None);
        let mut set = |x: usize, y: usize| b.rgba[(y * 40 + x) * 4 + 1] = 9;
        set(0, 0); // in the status bar
        set(5, 10);
        set(20, 12);
        set(7, 25);
        assert_eq!(changed_box(&a, &b, 2), boxed(5, 10, 21, 26));
        assert_eq!(changed_box(&a, &b, 0), boxed(0, 0, 21, 26));
        let other = Pixels {
            width: 30,
            height: 40,
            rgba: vec![0; 30 * 40 * 4],
        };
        assert!(changed_box(&a, &other, 2).is_some(), "another size differs");
    }

    #[test]
    fn pauses_start_short_and_grow_to_the_longest() {
        let mut pause = 0;
        let mut seen = Vec::new();
        for _ in 0..6 {
            pause = next_pause_ms(pause, 120);
            seen.push(pause);
        }
        assert_eq!(seen, vec![30, 45, 68, 102, 120, 120]);
        assert_eq!(next_pause_ms(0, 10), 10);
    }

    #[test]
    fn after_a_move_the_screen_must_stay_still_for_the_proof() {
        let mut judge = Judge::new(SpinnerPolicy::Ignore);
        assert_eq!(
            judge.agree(boxed(0, 300, W, H), W, H, 0, 40),
            None,
            "a transition"
        );
        assert_eq!(
            judge.agree(None, W, H, 40, 80),
            None,
            "still for 40 ms proves nothing"
        );
        assert_eq!(judge.agree(None, W, H, 80, 130), None);
        assert_eq!(
            judge.agree(None, W, H, 130, 170),
            Some(Agreement::Equal),
            "still from 40 to 170 ms"
        );
        // A slow animation caught between two of its frames, then moving again.
        let mut judge = Judge::new(SpinnerPolicy::Ignore);
        judge.agree(boxed(0, 300, W, H), W, H, 0, 40);
        assert_eq!(judge.agree(None, W, H, 40, 80), None);
        assert_eq!(judge.agree(boxed(0, 300, W, H), W, H, 80, 120), None);
        assert_eq!(
            judge.agree(None, W, H, 120, 160),
            None,
            "the proof starts again"
        );
    }

    #[test]
    fn equal_frames_and_a_caret_agree_at_once() {
        let mut judge = Judge::new(SpinnerPolicy::Wait);
        assert_eq!(judge.agree(None, W, H, 0, 40), Some(Agreement::Equal));
        assert_eq!(
            judge.agree(boxed(300, 500, 306, 560), W, H, 0, 40),
            Some(Agreement::Caret)
        );
    }

    #[test]
    fn a_spinner_agrees_only_once_it_kept_changing_in_place_and_only_if_ignored() {
        // One comparison, however far apart its captures, proves nothing.
        let spin = boxed(490, 1040, 590, 1140);
        assert_eq!(
            Judge::new(SpinnerPolicy::Ignore).agree(spin, W, H, 0, 500),
            None
        );
        for policy in [SpinnerPolicy::Ignore, SpinnerPolicy::Wait] {
            let mut judge = Judge::new(policy);
            assert_eq!(judge.agree(spin, W, H, 0, 100), None);
            // The bright dot moved to the other side of the ring.
            let turned = boxed(440, 1090, 470, 1140);
            assert_eq!(
                judge.agree(turned, W, H, 100, 200),
                None,
                "200 ms is not yet proof"
            );
            let later = judge.agree(spin, W, H, 200, 320);
            match policy {
                SpinnerPolicy::Ignore => assert_eq!(later, Some(Agreement::Spinner)),
                SpinnerPolicy::Wait => assert_eq!(later, None),
            }
        }
    }

    #[test]
    fn a_real_change_is_never_ignored() {
        let mut judge = Judge::new(SpinnerPolicy::Ignore);
        // A transition: the whole screen below the status bar, however long it lasts.
        for at in [100, 400, 800, 1600] {
            assert_eq!(judge.agree(boxed(0, 84, W, H), W, H, at / 2, at), None);
        }
        // A small box that moves (a switch knob sliding, then a dialog's button) is not
        // the same place changing.
        let mut judge = Judge::new(SpinnerPolicy::Ignore);
        assert_eq!(judge.agree(boxed(900, 300, 1000, 360), W, H, 0, 200), None);
        assert_eq!(
            judge.agree(boxed(100, 1800, 200, 1860), W, H, 200, 350),
            None
        );
        // A small box changing in place for less than the proof time (an animation ending).
        assert_eq!(
            judge.agree(boxed(100, 1800, 200, 1860), W, H, 350, 480),
            None
        );
        // A large change in between resets the proof.
        assert_eq!(judge.agree(boxed(0, 84, W, H), W, H, 480, 600), None);
        assert_eq!(
            judge.agree(boxed(100, 1800, 200, 1860), W, H, 600, 950),
            None
        );
    }
}
