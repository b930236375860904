//! The reference agrees with OpenCV itself: `tests/data/opencv_golden.txt` holds frame pairs
//! (described, not stored) and what `cv2` found on them (`tests/data/opencv_golden.py`):
//! changed pixel count and every external contour's bounding box and doubled area. The fast
//! implementation is checked against the same record.

use mobileuse_perception::{
    changed_regions, reference, regions, ChangedRegion, DiffParams, FrameView, PixelLayout, Rect,
};

struct Case {
    width: u32,
    height: u32,
    changed_pixels: usize,
    rects: Vec<[i64; 7]>,
    contours: Vec<ChangedRegion>,
}

fn parse() -> Vec<Case> {
    let text = include_str!("data/opencv_golden.txt");
    let mut cases: Vec<Case> = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let mut fields = line.split_whitespace();
        let kind = fields.next().unwrap();
        let n: Vec<i64> = fields.map(|f| f.parse().unwrap()).collect();
        match kind {
            "case" => cases.push(Case {
                width: n[0] as u32,
                height: n[1] as u32,
                changed_pixels: n[2] as usize,
                rects: Vec::new(),
                contours: Vec::new(),
            }),
            "rect" => cases.last_mut().unwrap().rects.push(n.try_into().unwrap()),
            "contour" => cases.last_mut().unwrap().contours.push(ChangedRegion {
                bounding_box: Rect {
                    x: n[0] as u32,
                    y: n[1] as u32,
                    width: n[2] as u32,
                    height: n[3] as u32,
                },
                contour_area_x2: n[4] as u64,
            }),
            other => panic!("unknown line kind {other}"),
        }
    }
    cases
}

/// The same frames as the Python script: a coloured gradient, and rectangles shifted by
/// per-channel deltas (clamped).
fn frames(case: &Case) -> (Vec<u8>, Vec<u8>) {
    let (w, h) = (case.width as i64, case.height as i64);
    let mut before = Vec::new();
    for y in 0..h {
        for x in 0..w {
            before.extend([
                (x * 7 + y * 13) % 256,
                (x * 3 + y * 5) % 256,
                (x * 11 + y) % 256,
            ]);
        }
    }
    let mut after = before.clone();
    for [rx, ry, rw, rh, dr, dg, db] in &case.rects {
        for y in *ry..(ry + rh).min(h) {
            for x in *rx..(rx + rw).min(w) {
                let i = ((y * w + x) * 3) as usize;
                for (c, d) in [dr, dg, db].into_iter().enumerate() {
                    after[i + c] = (before[i + c] + d).clamp(0, 255);
                }
            }
        }
    }
    let bytes = |v: Vec<i64>| v.into_iter().map(|b| b as u8).collect();
    (bytes(before), bytes(after))
}

#[test]
fn reference_and_fast_find_what_opencv_finds() {
    let cases = parse();
    assert!(cases.len() >= 100 && cases.iter().map(|c| c.contours.len()).sum::<usize>() > 150);
    let params = DiffParams::default();
    for (i, case) in cases.iter().enumerate() {
        let (a, b) = frames(case);
        let before = FrameView::new(&a, case.width, case.height, PixelLayout::Rgb8).unwrap();
        let after = FrameView::new(&b, case.width, case.height, PixelLayout::Rgb8).unwrap();
        let by_box = |mut r: Vec<ChangedRegion>| {
            r.sort_by_key(|c| c.bounding_box);
            r
        };
        let slow = reference::regions(&before, &after, &params).unwrap();
        assert_eq!(
            slow.changed_pixels, case.changed_pixels,
            "case {i}: changed pixels"
        );
        assert_eq!(
            by_box(slow.regions),
            case.contours,
            "case {i}: reference contours"
        );
        let fast = regions(&before, &after, &params).unwrap();
        assert_eq!(
            fast.changed_pixels, case.changed_pixels,
            "case {i}: fast changed pixels"
        );
        assert_eq!(
            by_box(fast.regions),
            case.contours,
            "case {i}: fast contours"
        );
        assert_eq!(
            changed_regions(&before, &after, &params),
            reference::changed_regions(&before, &after, &params),
            "case {i}: boxes"
        );
    }
}
