//! Perception for the Action Reflector: where two phone frames differ, as at most a few boxes,
//! drawn onto copies of both frames for the model; and whether anything visible changed at all.
//!
//! What lives where:
//! - [`frame`]: [`FrameView`] (a borrowed RGB8/RGBA8 buffer), [`Rect`], [`PerceptionError`].
//! - `mask` (private): the fused diff -> gray -> threshold pass into a bit-packed mask, and the
//!   separable dilation on it; `gray` (private): that pass's per-pixel test on RGBA rows
//!   (SSE2 on x86-64, the crate's one `unsafe` call, and a portable version).
//! - `regions` (private): runs, union-find, contour areas from 2x2 window counts, holes.
//! - [`draw`]: [`draw_boxes`] and [`annotated_pair`].
//! - [`encode`]: pixels to PNG and JPEG, and resizing: the project's one image encoder (the
//!   bridge serves frames with it, the reflectors and the model client encode with it).
//! - [`reference`]: the slow, obviously correct implementation the fast one is tested against.
//!
//! # The algorithm (the reference's semantics, OpenCV's numbers)
//! 1. `d = |before - after|` per channel; `gray = (9798 R + 19235 G + 3735 B + 2^14) >> 15`
//!    (OpenCV's `COLOR_RGB2GRAY` fixed point, bit-exact for all 2^24 inputs); changed where
//!    `gray > threshold_gray` (5).
//! 2. Dilation by a `kernel_px` x `kernel_px` (20x20) rectangle with OpenCV's default anchor
//!    `kernel_px / 2`: a changed pixel grows 9 pixels left and up, 10 right and down; outside
//!    the frame counts as unchanged.
//! 3. The external contours of the dilated mask: one per 8-connected component that does not
//!    lie in a hole of another component (what `findContours(RETR_EXTERNAL)` returns, with
//!    border pixels included as in OpenCV >= 3.2). Each gives its bounding box and the polygon
//!    area of the contour through its border pixels' centres (`contourArea`), which is
//!    `n4 + n3 / 2` over the component with its holes filled, where `nk` counts the 2x2
//!    windows with `k` pixels set. This is the reference's `area > 1000` exactly, not the pixel
//!    count (a solid `w x h` box has area `(w - 1)(h - 1)`, so a lone changed pixel, grown to
//!    20x20, has area 361 and is dropped).
//! 4. Regions with area > `min_area_px` are kept; if one of them covers at least
//!    `whole_screen_percent` (100: one box over the whole frame, the reference's rule) of the
//!    frame, the whole screen changed and there are no boxes; else, as in the reference,
//!    more than `max_boxes` (2) regions get no boxes at all (too many changes to point at;
//!    [`BeyondMax::Largest`] boxes the largest instead), and at most 2 are boxed, largest
//!    first, ties in raster order of their first pixel. Frames of different sizes (a
//!    rotation) count as a whole-screen change.
//!
//! # Why it is fast and why it gives the same boxes
//! Step 1 is one pass over both buffers that writes one bit per pixel: a row that is
//! byte-equal in both frames is one memcmp; two RGBA rows go through `gray` (SSE2 on x86-64:
//! 16 pixels per group, two `pmaddwd` per 4 pixels, no per-pixel branch). Step 2 is
//! separable: per row, each word spreads within itself by doubling shifts and takes from its
//! neighbour a run of ones that the neighbour's highest (or lowest) set bit gives; down the
//! columns, van Herk / Gil-Werman (prefix and suffix ORs in blocks of `kernel_px` rows, three
//! ORs per word). Step 3 works on runs of set bits, not pixels, and counts 2x2 windows with
//! word operations on a small mask per component (solid and empty words are counted whole);
//! only components with holes (Euler number from the same counts) fill them. Every step is
//! exact: the pixel count, the regions and the boxes are the reference's, whole-screen change
//! or not (there is no approximate early exit; the one shortcut, stopping at the first region
//! that settles "whole screen", is exact as `regions` explains).
//! [`reference`] does each step literally (per-pixel gray, a 2-D scatter of each changed
//! pixel's rectangle, flood fills), and `tests/equivalence.rs` checks that both give the same
//! regions on random frames (proptest) and on realistic 1080x2400 cases, and that the
//! reference agrees with OpenCV itself on cases recorded from `cv2` (`tests/opencv_golden.rs`).
//! `benches/vs_opencv.rs` times both against OpenCV's pipeline on frames of the simulated
//! phone and checks that OpenCV finds the same contours (top-level BENCH.md).

pub mod draw;
pub mod encode;
pub mod frame;
mod gray;
mod mask;
pub mod reference;
mod regions;

pub use draw::{annotated_pair, draw_boxes, draw_boxes_styled, BoxStyle};
pub use frame::{FrameView, PerceptionError, PixelLayout, Rect};

/// The parameters of [`changed_regions`]; the defaults are the reference's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DiffParams {
    /// A pixel changed when the gray value of the difference is above this.
    pub threshold_gray: u8,
    /// Side of the square dilation kernel; 0 is treated as 1 (no dilation).
    pub kernel_px: u32,
    /// Regions whose contour area is at most this are dropped.
    pub min_area_px: u32,
    /// At most this many boxes.
    pub max_boxes: usize,
    /// What to draw when more regions than `max_boxes` changed.
    pub beyond_max: BeyondMax,
    /// A kept region whose box covers at least this share of the frame means the whole
    /// screen changed: 100 (the default, the reference's rule) is one box over the whole
    /// frame; 90 also takes a page change that leaves the status bar as it was.
    pub whole_screen_percent: u32,
}

/// What Perception does when more regions changed than it may box.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BeyondMax {
    /// The reference's rule: too many changes to point at, so no boxes and nothing said
    /// about them.
    NoBoxes,
    /// Box the `max_boxes` largest (this project's earlier choice).
    Largest,
}

impl Default for DiffParams {
    fn default() -> Self {
        Self {
            threshold_gray: 5,
            kernel_px: 20,
            min_area_px: 1000,
            max_boxes: 2,
            beyond_max: BeyondMax::NoBoxes,
            whole_screen_percent: 100,
        }
    }
}

/// What changed between two frames.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Changes {
    /// The largest changed regions, largest first; empty when nothing (big enough) changed or
    /// the whole screen did.
    pub boxes: Vec<Rect>,
    pub whole_screen: bool,
    /// More regions changed than `max_boxes` and [`BeyondMax::NoBoxes`] drew none: there is
    /// nothing to point at.
    pub too_many: bool,
    /// Pixels whose difference is above the threshold, before dilation.
    pub changed_pixels: usize,
}

/// One external contour of the dilated change mask.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChangedRegion {
    pub bounding_box: Rect,
    /// Twice the contour's polygon area (an integer: the area is a multiple of 1/2).
    pub contour_area_x2: u64,
}

impl ChangedRegion {
    pub fn contour_area_px(&self) -> f64 {
        self.contour_area_x2 as f64 / 2.0
    }
}

/// Every external contour of the dilated change mask, before filtering.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Regions {
    /// In raster order of each region's first pixel.
    pub regions: Vec<ChangedRegion>,
    pub changed_pixels: usize,
}

/// The changed regions between two frames of the same size, as boxes (see the crate docs).
pub fn changed_regions(
    before: &FrameView<'_>,
    after: &FrameView<'_>,
    params: &DiffParams,
) -> Changes {
    if !before.same_size(after) {
        return size_change(after);
    }
    let frame_area = u64::from(before.width()) * u64::from(before.height());
    let rule = regions::WholeScreenRule {
        min_area_x2: 2 * u64::from(params.min_area_px),
        // The smallest box area b with b * 100 >= percent * frame_area.
        min_box_area_px: (u64::from(params.whole_screen_percent) * frame_area).div_ceil(100),
    };
    match scan(before, after, params, Some(rule)) {
        (Some(found), changed_pixels) => select(
            &Regions {
                regions: found,
                changed_pixels,
            },
            before,
            params,
        ),
        (None, changed_pixels) => Changes {
            boxes: Vec::new(),
            whole_screen: true,
            too_many: false,
            changed_pixels,
        },
    }
}

/// All external regions between two frames of the same size; `None` when the sizes differ.
pub fn regions(
    before: &FrameView<'_>,
    after: &FrameView<'_>,
    params: &DiffParams,
) -> Option<Regions> {
    when_same_size(before, after, params, |before, after, params| {
        match scan(before, after, params, None) {
            (Some(regions), changed_pixels) => Some(Regions {
                regions,
                changed_pixels,
            }),
            (None, _) => None, // not reached: without a rule the scan is never cut short
        }
    })
}

/// `find`'s regions when the frames have the same size; `None` when they differ (the rule
/// of both [`regions`] and [`reference::regions`]).
pub(crate) fn when_same_size(
    before: &FrameView<'_>,
    after: &FrameView<'_>,
    params: &DiffParams,
    find: impl FnOnce(&FrameView<'_>, &FrameView<'_>, &DiffParams) -> Option<Regions>,
) -> Option<Regions> {
    if !before.same_size(after) {
        return None;
    }
    find(before, after, params)
}

/// Steps 1 to 3; `None` regions when `rule` found a whole-screen change.
fn scan(
    before: &FrameView<'_>,
    after: &FrameView<'_>,
    params: &DiffParams,
    rule: Option<regions::WholeScreenRule>,
) -> (Option<Vec<ChangedRegion>>, usize) {
    let (mut mask, changed_pixels) = mask::threshold_mask(before, after, params.threshold_gray, 0);
    if changed_pixels == 0 {
        return (Some(Vec::new()), 0);
    }
    mask::dilate(&mut mask, params.kernel_px as usize);
    (regions::external_regions(mask, rule), changed_pixels)
}

/// The result for frames of different sizes: the whole screen changed.
pub(crate) fn size_change(after: &FrameView<'_>) -> Changes {
    Changes {
        boxes: Vec::new(),
        whole_screen: true,
        too_many: false,
        changed_pixels: after.width() as usize * after.height() as usize,
    }
}

/// Step 4 of the algorithm, shared by the fast and the reference implementation.
pub(crate) fn select(found: &Regions, frame: &FrameView<'_>, params: &DiffParams) -> Changes {
    let frame_area = u64::from(frame.width()) * u64::from(frame.height());
    let mut kept: Vec<ChangedRegion> = found
        .regions
        .iter()
        .copied()
        .filter(|r| r.contour_area_x2 > 2 * u64::from(params.min_area_px))
        .collect();
    let whole_screen = kept.iter().any(|r| {
        r.bounding_box.area_px() * 100 >= u64::from(params.whole_screen_percent) * frame_area
    });
    if whole_screen {
        kept.clear();
    }
    let too_many = kept.len() > params.max_boxes && params.beyond_max == BeyondMax::NoBoxes;
    if too_many {
        kept.clear();
    }
    // Stable: equal areas keep raster order.
    kept.sort_by_key(|r| std::cmp::Reverse(r.contour_area_x2));
    Changes {
        boxes: kept
            .iter()
            .take(params.max_boxes)
            .map(|r| r.bounding_box)
            .collect(),
        whole_screen,
        too_many,
        changed_pixels: found.changed_pixels,
    }
}

/// The default height of the status bar strip ignored by [`no_visible_change`] and by the
/// bridge's content hash: the reference's 3.5% of the frame height, rounded up (84 px on a
/// 2400 px tall frame).
pub fn default_status_bar_px(height_px: u32) -> u32 {
    // At most u32::MAX * 35 / 1000, which fits.
    (u64::from(height_px) * 35).div_ceil(1000) as u32
}

/// Whether nothing visible changed below the status bar (the top `status_bar_px` rows, whose
/// clock and icons change on their own): no pixel there has a gray difference above the
/// default threshold. Frames of different sizes have changed.
pub fn no_visible_change(
    before: &FrameView<'_>,
    after: &FrameView<'_>,
    status_bar_px: u32,
) -> bool {
    before.same_size(after)
        && !mask::any_change(
            before,
            after,
            DiffParams::default().threshold_gray,
            status_bar_px.min(before.height()) as usize,
        )
}
