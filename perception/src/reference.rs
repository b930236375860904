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
    if !before.same_size(after) {
        return None;
    }
    let (w, h) = (before.width() as usize, before.height() as usize);

    // 1. Threshold.
    let mut changed = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            changed[y * w + x] =
                gray_of_difference(before, after, x as u32, y as u32) > params.threshold_gray;
        }
    }
    let changed_pixels = changed.iter().filter(|&&c| c).count();

    // 2. Dilation: out(x, y) is set when in(x + i - a, y + j - a) is, for some 0 <= i, j < k.
    //    So each set pixel (sx, sy) sets out(sx - i + a, sy - j + a) for all i, j: a k x k
    //    square. A horizontal run of set pixels sx0..=sx1 paints the union of its pixels'
    //    squares, the rectangle sx0 + a - (k - 1) ..= sx1 + a over the same k rows.
    let k = params.kernel_px.max(1) as i64;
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

    // 3. 8-connected components by flood fill, numbered in raster order.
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

    // Each component with its holes filled: on its box plus a one-pixel margin, everything
    // not reachable 4-wise from the margin through pixels outside the component.
    let filled: Vec<Vec<bool>> = components
        .iter()
        .enumerate()
        .map(|(id, (b, _))| filled_component(&label, w, id as u32, b))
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
        // The contour's polygon area: each 2x2 window of the filled grid adds 1 if all four
        // pixels are set, 1/2 if three are.
        let (gw, gh) = (
            bounding_box.width as usize + 2,
            bounding_box.height as usize + 2,
        );
        let grid = &filled[d];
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
        regions.push(ChangedRegion {
            bounding_box,
            contour_area_x2: area_x2,
        });
    }
    Some(Regions {
        regions,
        changed_pixels,
    })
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
