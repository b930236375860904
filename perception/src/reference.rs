//! The slow, literal implementation the fast one is tested against. Each step is written the
//! obvious way, pixel by pixel, so that it can be read against the algorithm in the crate
//! docs; only step 4 (filtering and choosing boxes) is shared with the fast path.
//!
//! It is hundreds of times slower than [`crate::changed_regions`]: use it in tests only.

use std::collections::VecDeque;

use crate::frame::{FrameView, Rect};
use crate::{select, size_change, ChangedRegion, Changes, DiffParams, Regions};

/// [`crate::changed_regions`], the slow way.
pub fn changed_regions(
    before: &FrameView<'_>,
    after: &FrameView<'_>,
    params: &DiffParams,
) -> Changes {
    match regions(before, after, params) {
        Some(found) => select(&found, before, params),
        None => size_change(after),
    }
}

/// The rounded gray value of the per-channel absolute difference, as OpenCV computes
/// `cvtColor(absdiff(a, b), COLOR_BGR2GRAY)` (15-bit fixed point weights).
pub fn gray_of_difference(before: &FrameView<'_>, after: &FrameView<'_>, x: u32, y: u32) -> u8 {
    let (a, b) = (before.rgb(x, y), after.rgb(x, y));
    let d = |i: usize| u32::from(a[i].abs_diff(b[i]));
    ((9798 * d(0) + 19235 * d(1) + 3735 * d(2) + (1 << 14)) >> 15) as u8
}

/// [`crate::regions`], the slow way.
pub fn regions(
    before: &FrameView<'_>,
    after: &FrameView<'_>,
    params: &DiffParams,
) -> Option<Regions> {
    crate::when_same_size(before, after, params, |before, after, params| {
        Some(literal_regions(before, after, params))
    })
}

/// Steps 1 to 3 on two frames of the same size, one literal step after the other.
fn literal_regions(before: &FrameView<'_>, after: &FrameView<'_>, params: &DiffParams) -> Regions {
    let (w, h) = (before.width() as usize, before.height() as usize);
    let changed = threshold(before, after, params.threshold_gray);
    let changed_pixels = changed.iter().filter(|&&c| c).count();
    let dilated = dilate(&changed, w, h, params.kernel_px);
    let (label, components) = components(&dilated, w, h);
    Regions {
        regions: external_contours(&label, w, &components),
        changed_pixels,
    }
}

/// 1. Threshold: whether each pixel's gray difference is above `threshold_gray`.
fn threshold(before: &FrameView<'_>, after: &FrameView<'_>, threshold_gray: u8) -> Vec<bool> {
    let (w, h) = (before.width() as usize, before.height() as usize);
    let mut changed = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            changed[y * w + x] =
                gray_of_difference(before, after, x as u32, y as u32) > threshold_gray;
        }
    }
    changed
}

/// 2. Dilation: out(x, y) is set when in(x + i - a, y + j - a) is, for some 0 <= i, j < k.
///    So each set pixel (sx, sy) sets out(sx - i + a, sy - j + a) for all i, j: a k x k
///    square. A horizontal run of set pixels sx0..=sx1 paints the union of its pixels'
///    squares, the rectangle sx0 + a - (k - 1) ..= sx1 + a over the same k rows.
fn dilate(changed: &[bool], w: usize, h: usize, kernel_px: u32) -> Vec<bool> {
    let k = kernel_px.max(1) as i64;
    let a = k / 2;
    let mut dilated = vec![false; w * h];
    for sy in 0..h as i64 {
        let row_in = &changed[sy as usize * w..(sy as usize + 1) * w];
        let mut sx = 0;
        while sx < w {
            if !row_in[sx] {
                sx += 1;
                continue;
            }
            let run_start = sx;
            while sx < w && row_in[sx] {
                sx += 1;
            }
            let x0 = (run_start as i64 + a - (k - 1)).max(0) as usize;
            let x1 = ((sx - 1) as i64 + a).min(w as i64 - 1) as usize;
            for j in 0..k {
                let oy = sy - j + a;
                if (0..h as i64).contains(&oy) {
                    let row = oy as usize * w;
                    dilated[row + x0..=row + x1].fill(true);
                }
            }
        }
    }
    dilated
}

/// 3. 8-connected components by flood fill, numbered in raster order: each pixel's label
///    (`u32::MAX` for none) and each component's bounding box and first pixel.
fn components(dilated: &[bool], w: usize, h: usize) -> (Vec<u32>, Vec<(Rect, usize)>) {
    let mut label = vec![u32::MAX; w * h];
    let mut components: Vec<(Rect, usize)> = Vec::new(); // bounding box, first pixel
    for start in 0..w * h {
        if !dilated[start] || label[start] != u32::MAX {
            continue;
        }
        let id = components.len() as u32;
        let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
        let mut queue = VecDeque::from([start]);
        label[start] = id;
        while let Some(p) = queue.pop_front() {
            let (px, py) = (p % w, p / w);
            (x0, y0, x1, y1) = (x0.min(px), y0.min(py), x1.max(px), y1.max(py));
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (nx, ny) = (px as i64 + dx, py as i64 + dy);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let q = ny as usize * w + nx as usize;
                    if dilated[q] && label[q] == u32::MAX {
                        label[q] = id;
                        queue.push_back(q);
                    }
                }
            }
        }
        let bounding_box = Rect {
            x: x0 as u32,
            y: y0 as u32,
            width: (x1 - x0 + 1) as u32,
            height: (y1 - y0 + 1) as u32,
        };
        components.push((bounding_box, start));
    }
    (label, components)
}

/// The external contours: every component not nested in another's filled area, with its
/// contour's polygon area.
fn external_contours(label: &[u32], w: usize, components: &[(Rect, usize)]) -> Vec<ChangedRegion> {
    // Each component with its holes filled: on its box plus a one-pixel margin, everything
    // not reachable 4-wise from the margin through pixels outside the component.
    let filled: Vec<Vec<bool>> = components
        .iter()
        .enumerate()
        .map(|(id, (b, _))| filled_component(label, w, id as u32, b))
        .collect();
    let is_filled = |c: usize, p: usize| {
        let b = components[c].0;
        let (px, py) = ((p % w) as u32, (p / w) as u32);
        let gw = b.width as usize + 2;
        px >= b.x
            && py >= b.y
            && px < b.right()
            && py < b.bottom()
            && filled[c][(py - b.y + 1) as usize * gw + (px - b.x + 1) as usize]
    };
    let mut regions = Vec::new();
    for (d, &(bounding_box, first)) in components.iter().enumerate() {
        // Nested: inside another component's filled area, so no external contour.
        if (0..components.len()).any(|c| c != d && is_filled(c, first)) {
            continue;
        }
        regions.push(ChangedRegion {
            bounding_box,
            contour_area_x2: contour_area_x2(&filled[d], &bounding_box),
        });
    }
    regions
}

/// Twice the contour's polygon area: each 2x2 window of the filled grid (the box plus a
/// one-pixel margin) adds 1 if all four pixels are set, 1/2 if three are.
fn contour_area_x2(grid: &[bool], bounding_box: &Rect) -> u64 {
    let (gw, gh) = (
        bounding_box.width as usize + 2,
        bounding_box.height as usize + 2,
    );
    let mut area_x2 = 0;
    for y in 0..gh - 1 {
        for x in 0..gw - 1 {
            let set = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .iter()
                .filter(|(dx, dy)| grid[(y + dy) * gw + x + dx])
                .count();
            area_x2 += match set {
                4 => 2,
                3 => 1,
                _ => 0,
            };
        }
    }
    area_x2
}

fn filled_component(label: &[u32], w: usize, id: u32, b: &Rect) -> Vec<bool> {
    let (gw, gh) = (b.width as usize + 2, b.height as usize + 2);
    let inside = |gx: usize, gy: usize| {
        gx >= 1
            && gy >= 1
            && gx <= b.width as usize
            && gy <= b.height as usize
            && label[(b.y as usize + gy - 1) * w + b.x as usize + gx - 1] == id
    };
    let mut outside = vec![false; gw * gh];
    let mut queue = VecDeque::from([(0usize, 0usize)]);
    outside[0] = true;
    while let Some((x, y)) = queue.pop_front() {
        let neighbours = [
            (x.wrapping_sub(1), y),
            (x + 1, y),
            (x, y.wrapping_sub(1)),
            (x, y + 1),
        ];
        for (nx, ny) in neighbours {
            if nx < gw && ny < gh && !outside[ny * gw + nx] && !inside(nx, ny) {
                outside[ny * gw + nx] = true;
                queue.push_back((nx, ny));
            }
        }
    }
    outside.iter().map(|&o| !o).collect()
}
