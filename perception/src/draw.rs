//! Drawing the boxes onto copies of the frames, for the model.

use image::{Rgba, RgbaImage};

use crate::frame::{FrameView, Rect};

/// How a box is drawn: a rectangle outline inside the box's edges.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoxStyle {
    pub color: [u8; 4],
    pub thickness_px: u32,
}

impl Default for BoxStyle {
    /// Opaque red, 4 pixels: visible on a 1080-wide frame once it is scaled for a model.
    fn default() -> Self {
        Self {
            color: [255, 0, 0, 255],
            thickness_px: 4,
        }
    }
}

/// Draws each box's outline onto `image` in the default style. Boxes are clipped to the image.
pub fn draw_boxes(image: &mut RgbaImage, boxes: &[Rect]) {
    draw_boxes_styled(image, boxes, BoxStyle::default());
}

/// Draws each box's outline onto `image`, `style.thickness_px` wide on the inside of the box
/// (the whole box when it is thinner than twice that). Boxes are clipped to the image.
pub fn draw_boxes_styled(image: &mut RgbaImage, boxes: &[Rect], style: BoxStyle) {
    let (w, h) = image.dimensions();
    let color = Rgba(style.color);
    let t = style.thickness_px.max(1);
    for b in boxes {
        let (x0, y0) = (b.x.min(w), b.y.min(h));
        let (x1, y1) = (
            b.x.saturating_add(b.width).min(w),
            b.y.saturating_add(b.height).min(h),
        );
        for y in y0..y1 {
            let in_band_y = y < b.y.saturating_add(t) || y + t >= b.bottom();
            for x in x0..x1 {
                if in_band_y || x < b.x.saturating_add(t) || x + t >= b.right() {
                    image.put_pixel(x, y, color);
                }
            }
        }
    }
}

/// RGBA copies of both frames with the boxes drawn on each, in the default style.
pub fn annotated_pair(
    before: &FrameView<'_>,
    after: &FrameView<'_>,
    boxes: &[Rect],
) -> (RgbaImage, RgbaImage) {
    let (mut b, mut a) = (before.to_rgba(), after.to_rgba());
    draw_boxes(&mut b, boxes);
    draw_boxes(&mut a, boxes);
    (b, a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_outline_is_drawn_inside_the_box_and_the_inside_is_kept() {
        let mut img = RgbaImage::from_pixel(100, 100, Rgba([1, 2, 3, 255]));
        let b = Rect {
            x: 10,
            y: 20,
            width: 30,
            height: 40,
        };
        draw_boxes(&mut img, &[b]);
        let red = Rgba([255, 0, 0, 255]);
        for (x, y) in [(10, 20), (39, 59), (13, 40), (36, 40), (25, 23), (25, 56)] {
            assert_eq!(*img.get_pixel(x, y), red, "({x},{y})");
        }
        for (x, y) in [
            (9, 20),
            (40, 59),
            (14, 40),
            (35, 40),
            (25, 24),
            (25, 55),
            (25, 60),
        ] {
            assert_eq!(*img.get_pixel(x, y), Rgba([1, 2, 3, 255]), "({x},{y})");
        }
    }

    #[test]
    fn boxes_past_the_edge_are_clipped() {
        let mut img = RgbaImage::new(20, 20);
        draw_boxes(
            &mut img,
            &[Rect {
                x: 15,
                y: 15,
                width: 100,
                height: 100,
            }],
        );
        assert_eq!(img.get_pixel(19, 19).0, [0, 0, 0, 0]);
        assert_eq!(img.get_pixel(15, 19).0, [255, 0, 0, 255]);
    }
}
