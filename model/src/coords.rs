//! Coordinate contracts: how each model family writes a point, and the mapping between that
//! model space and device pixels in both directions.
//!
//! `device = coordinate / model_space_size * screen_size`, rounded and clamped into the
//! screen. The reverse (`device -> model`) is used to show past actions to the model in its
//! own coordinates.

use mobileuse_protocol::messages::{Action, Point, Size};
use serde::{Deserialize, Serialize};

use crate::config::ModelFamily;
use crate::error::ModelError;

/// Qwen2.5-VL's patch factor: each side of the resized image is a multiple of this.
pub const QWEN25_FACTOR: u32 = 28;
/// Qwen2.5-VL's default lower bound on the resized image's area.
pub const QWEN25_MIN_PIXELS: u64 = 4 * 28 * 28;
/// Qwen2.5-VL's default upper bound on the resized image's area.
pub const QWEN25_MAX_PIXELS: u64 = 16384 * 28 * 28;
/// UI-TARS-1.5's lower bound on the resized image's area (its upper bound is Qwen2.5-VL's).
pub const UI_TARS_MIN_PIXELS: u64 = 100 * 28 * 28;
/// How far past the model space's edge a point may lie and still be taken (clamped onto
/// the edge): 1% of each side. Beyond that a point is refused, not clamped.
pub const EDGE_TOLERANCE: f64 = 0.01;
/// The reference implementation refuses images more elongated than this.
pub const QWEN25_MAX_RATIO: f64 = 200.0;

/// A point as the model wrote it (model-space units, possibly fractional).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModelPoint {
    pub x: f64,
    pub y: f64,
}

impl ModelPoint {
    pub fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }
}

/// The width and height of the space the model's coordinates live in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelSpace {
    pub width: u32,
    pub height: u32,
}

/// The action as the model meant it: [`Action`] with model-space coordinates. Its name
/// ([`Action::name`]) and JSON form are those of the device action.
pub type ModelAction = Action<ModelPoint>;

/// Qwen2.5-VL's `smart_resize`: the `(height, width)` the model sees an image of
/// `height x width` at. Each side becomes a multiple of `factor` (rounded half to even, as
/// Python's `round` does), then the area is scaled into `[min_pixels, max_pixels]` keeping
/// the aspect ratio (flooring when scaling down, ceiling when scaling up).
pub fn smart_resize(
    height: u32,
    width: u32,
    factor: u32,
    min_pixels: u64,
    max_pixels: u64,
) -> Result<(u32, u32), ModelError> {
    if height == 0 || width == 0 || factor == 0 {
        return Err(ModelError::Config(format!(
            "smart_resize of a {width}x{height} image with factor {factor} is undefined"
        )));
    }
    let (h, w, f) = (f64::from(height), f64::from(width), f64::from(factor));
    if h.max(w) / h.min(w) > QWEN25_MAX_RATIO {
        return Err(ModelError::Config(format!(
            "a {width}x{height} image is more elongated than {QWEN25_MAX_RATIO}:1; Qwen2.5-VL refuses it"
        )));
    }
    let round_by = |v: f64| (v / f).round_ties_even() * f;
    let floor_by = |v: f64| (v / f).floor() * f;
    let ceil_by = |v: f64| (v / f).ceil() * f;
    let mut h_bar = f.max(round_by(h));
    let mut w_bar = f.max(round_by(w));
    if h_bar * w_bar > max_pixels as f64 {
        let beta = ((h * w) / max_pixels as f64).sqrt();
        h_bar = f.max(floor_by(h / beta));
        w_bar = f.max(floor_by(w / beta));
    } else if h_bar * w_bar < min_pixels as f64 {
        let beta = (min_pixels as f64 / (h * w)).sqrt();
        h_bar = ceil_by(h * beta);
        w_bar = ceil_by(w * beta);
    }
    Ok((h_bar as u32, w_bar as u32))
}

/// One model family's coordinate contract on one screen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CoordinateContract {
    pub family: ModelFamily,
    /// The device screen (and the screenshot as captured), in pixels.
    pub screen: Size,
    /// The space the model's coordinates live in.
    pub model_space: ModelSpace,
}

impl CoordinateContract {
    pub fn new(family: ModelFamily, screen: Size) -> Result<Self, ModelError> {
        if screen.width == 0 || screen.height == 0 {
            return Err(ModelError::Config(format!(
                "screen size {}x{} has a zero side",
                screen.width, screen.height
            )));
        }
        let resized = |min_pixels| -> Result<ModelSpace, ModelError> {
            let (height, width) = smart_resize(
                screen.height,
                screen.width,
                QWEN25_FACTOR,
                min_pixels,
                QWEN25_MAX_PIXELS,
            )?;
            Ok(ModelSpace { width, height })
        };
        let model_space = match family {
            ModelFamily::Qwen25Vl => resized(QWEN25_MIN_PIXELS)?,
            ModelFamily::UiTars => resized(UI_TARS_MIN_PIXELS)?,
            // 0..=999 means a space 1000 units wide: 999 is the last unit, 500 the centre.
            ModelFamily::Qwen3Vl
            | ModelFamily::AutoGlm
            | ModelFamily::UiTars10
            | ModelFamily::Seed
            | ModelFamily::Normalized1000 => ModelSpace {
                width: 1000,
                height: 1000,
            },
            ModelFamily::Pixels | ModelFamily::FunctionCalling => ModelSpace {
                width: screen.width,
                height: screen.height,
            },
        };
        Ok(Self {
            family,
            screen,
            model_space,
        })
    }

    /// A contract in the family's syntax whose model space is the device's own pixels (for
    /// actions a person writes by hand, e.g. `mobileuse act`).
    pub fn device_pixels(family: ModelFamily, screen: Size) -> Result<Self, ModelError> {
        let mut contract = Self::new(family, screen)?;
        contract.model_space = ModelSpace {
            width: screen.width,
            height: screen.height,
        };
        Ok(contract)
    }

    /// The largest coordinate value the model may write on each axis: the space's size, or
    /// one less for the families that count 0..=999 in a space of 1000.
    pub fn model_max(&self) -> (f64, f64) {
        let (w, h) = (
            f64::from(self.model_space.width),
            f64::from(self.model_space.height),
        );
        match self.family {
            ModelFamily::Qwen3Vl | ModelFamily::AutoGlm => (w - 1.0, h - 1.0),
            _ => (w, h),
        }
    }

    /// The size the model's server shrinks the screenshot to before the model sees it, when
    /// it shrinks it (a Qwen2.5-VL or UI-TARS `smart_resize` past its pixel budget): asking
    /// the bridge for that size sends the model the same image in fewer bytes. `None` when
    /// the model sees the screenshot at its own size, or nearly (`smart_resize` only rounding
    /// each side to a multiple of 28, which the server does anyway).
    pub fn image_size(&self) -> Option<Size> {
        let pixels = matches!(self.family, ModelFamily::Qwen25Vl | ModelFamily::UiTars);
        let space = self.model_space;
        let shrinks = space.width < self.screen.width && space.height < self.screen.height;
        (pixels && shrinks).then_some(Size {
            width: space.width,
            height: space.height,
        })
    }

    /// The resolution stated to the model, e.g. `1092x2408`.
    pub fn resolution(&self) -> String {
        format!("{}x{}", self.model_space.width, self.model_space.height)
    }

    /// One sentence for the prompt saying how to write coordinates.
    pub fn coordinate_rule(&self) -> String {
        match self.family {
            ModelFamily::Qwen25Vl
            | ModelFamily::UiTars
            | ModelFamily::Pixels
            | ModelFamily::FunctionCalling => format!(
                "The screenshot is {} pixels (width x height). Coordinates are absolute pixels in that image: x from 0 (left) to {} (right), y from 0 (top) to {} (bottom).",
                self.resolution(),
                self.model_space.width.saturating_sub(1),
                self.model_space.height.saturating_sub(1)
            ),
            ModelFamily::Qwen3Vl | ModelFamily::AutoGlm => "Coordinates are relative: x and y each run from 0 (left/top edge) to 999 (right/bottom edge) whatever the screenshot's size.".to_string(),
            ModelFamily::Normalized1000 | ModelFamily::UiTars10 | ModelFamily::Seed => "Coordinates are normalized: x and y each run from 0 (left/top edge) to 1000 (right/bottom edge) whatever the screenshot's size.".to_string(),
        }
    }

    /// Model space to device pixels, clamped into the screen.
    pub fn to_device(&self, p: ModelPoint) -> Point {
        let map = |v: f64, model: u32, screen: u32| -> i32 {
            let scaled = v / f64::from(model) * f64::from(screen);
            let max = f64::from(screen.saturating_sub(1));
            let clamped = if scaled.is_finite() {
                scaled.round().clamp(0.0, max)
            } else {
                0.0
            };
            clamped as i32
        };
        Point {
            x: map(p.x, self.model_space.width, self.screen.width),
            y: map(p.y, self.model_space.height, self.screen.height),
        }
    }

    /// Device pixels to model space (rounded to whole model units, clamped to the range the
    /// model may write).
    pub fn to_model(&self, p: Point) -> ModelPoint {
        let (max_x, max_y) = self.model_max();
        let map = |v: i32, model: u32, screen: u32, max: f64| -> f64 {
            (f64::from(v) / f64::from(screen) * f64::from(model))
                .round()
                .clamp(0.0, max)
        };
        ModelPoint {
            x: map(p.x, self.model_space.width, self.screen.width, max_x),
            y: map(p.y, self.model_space.height, self.screen.height, max_y),
        }
    }

    /// Whether a model point lies in the model space, with [`EDGE_TOLERANCE`] (models
    /// overshoot edges a little; those points are clamped onto the edge).
    pub fn accepts(&self, p: ModelPoint) -> bool {
        let (max_x, max_y) = self.model_max();
        let tol_x = (max_x * EDGE_TOLERANCE).max(1.0);
        let tol_y = (max_y * EDGE_TOLERANCE).max(1.0);
        p.x.is_finite()
            && p.y.is_finite()
            && p.x >= -tol_x
            && p.y >= -tol_y
            && p.x <= max_x + tol_x
            && p.y <= max_y + tol_y
    }

    /// The action in device pixels.
    pub fn to_device_action(&self, action: &ModelAction) -> Action {
        action.clone().map_points(|p| self.to_device(p))
    }

    /// A device action in the model's coordinates (for showing history to the model).
    pub fn to_model_action(&self, action: &Action) -> ModelAction {
        action.clone().map_points(|p| self.to_model(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smart_resize_rounds_half_to_even_like_python() {
        // 70 / 28 = 2.5 rounds to 2 (Python's round), 98 / 28 = 3.5 rounds to 4.
        assert_eq!(smart_resize(98, 70, 28, 0, u64::MAX).unwrap(), (112, 56));
        assert_eq!(smart_resize(14, 14, 28, 0, u64::MAX).unwrap(), (28, 28));
    }

    #[test]
    fn smart_resize_refuses_degenerate_images() {
        assert!(smart_resize(0, 10, 28, QWEN25_MIN_PIXELS, QWEN25_MAX_PIXELS).is_err());
        assert!(smart_resize(10, 2100, 28, QWEN25_MIN_PIXELS, QWEN25_MAX_PIXELS).is_err());
    }

    #[test]
    fn the_image_is_asked_smaller_only_when_the_server_would_shrink_it() {
        let phone = Size {
            width: 1080,
            height: 2400,
        };
        for family in [
            ModelFamily::Qwen25Vl,
            ModelFamily::UiTars,
            ModelFamily::Seed,
        ] {
            let contract = CoordinateContract::new(family, phone).unwrap();
            assert_eq!(contract.image_size(), None, "{family:?}: rounding only");
        }
        let tablet = Size {
            width: 4000,
            height: 4000,
        };
        let qwen = CoordinateContract::new(ModelFamily::Qwen25Vl, tablet).unwrap();
        let size = qwen.image_size().expect("past the pixel budget");
        assert_eq!((size.width, size.height), (3584, 3584));
        assert!(u64::from(size.width * size.height) <= QWEN25_MAX_PIXELS);
        let normalized = CoordinateContract::new(ModelFamily::Qwen3Vl, tablet).unwrap();
        assert_eq!(
            normalized.image_size(),
            None,
            "relative coordinates: any size"
        );
    }
}
