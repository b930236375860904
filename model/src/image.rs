//! How images are encoded for the model: each role's `[ROLE.model] image` (`--model-image`,
//! `MOBILEUSE_MODEL_IMAGE`) says what the server is sent, and the roles ask the bridge for
//! frames already in that encoding ([`ImageEncoding::frame_request`]), so an image is
//! encoded once, where the pixels are. The resolution never changes here: the coordinate contract of the
//! model's family is computed on the frame's own size.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use mobileuse_perception::encode;
use mobileuse_protocol::{Device, Frame, FrameId, FrameRequest, ImageFormat, Size};

use crate::chat::{ChatMessage, ContentPart, ImageData, ImageMime};
use crate::error::ModelError;

/// What an image is sent as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageEncoding {
    /// As it came (the bridge's PNG): lossless, about twice the bytes of `jpeg:80` on a
    /// phone screen.
    Png,
    /// JPEG at this quality (1..=100).
    Jpeg { quality: u8 },
}

impl Default for ImageEncoding {
    /// `jpeg:80` (4:2:0, optimized Huffman tables): the simulated phone's 1080x2400 screens
    /// average 87 KB (149 KB at most, over 120 frames of the suite) instead of the PNG's
    /// 258 KB, text still sharp.
    fn default() -> Self {
        ImageEncoding::Jpeg { quality: 80 }
    }
}

impl fmt::Display for ImageEncoding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ImageEncoding::Png => f.write_str("png"),
            ImageEncoding::Jpeg { quality } => write!(f, "jpeg:{quality}"),
        }
    }
}

impl FromStr for ImageEncoding {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim().to_ascii_lowercase();
        let wrong = || format!("image encoding {s:?}: use png, jpeg or jpeg:QUALITY (1-100)");
        match s.split_once(':') {
            None if s == "png" => Ok(ImageEncoding::Png),
            None if s == "jpeg" || s == "jpg" => Ok(ImageEncoding::default()),
            Some(("jpeg" | "jpg", q)) => match q.parse::<u8>() {
                Ok(quality @ 1..=100) => Ok(ImageEncoding::Jpeg { quality }),
                _ => Err(wrong()),
            },
            _ => Err(wrong()),
        }
    }
}

impl Serialize for ImageEncoding {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for ImageEncoding {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// A frame the bridge holds, in the form `request` asks; the error says which frame and why.
pub async fn fetch_frame(
    device: &Device,
    frame_id: &FrameId,
    request: FrameRequest,
) -> Result<Frame, String> {
    device
        .frame(frame_id, request)
        .await
        .map_err(|e| format!("cannot fetch frame {frame_id} from its device bridge: {e}"))
}

impl ImageEncoding {
    /// `image` as this encoding wants it (the same data when it already is).
    pub fn encode(self, image: &ImageData) -> Result<ImageData, ModelError> {
        if self.accepts(image.mime) {
            return Ok(image.clone());
        }
        let decoded = encode::decode(&image.bytes).map_err(|e| {
            ModelError::Image(format!("cannot decode a {}: {e}", image.mime.as_str()))
        })?;
        self.encode_rgba(&decoded.rgba, decoded.width, decoded.height)
    }

    /// RGBA pixels (e.g. a frame with boxes drawn on it) in this encoding.
    pub fn encode_rgba(
        self,
        rgba: &[u8],
        width: u32,
        height: u32,
    ) -> Result<ImageData, ModelError> {
        let failed =
            |e: encode::EncodeError| ModelError::Image(format!("cannot encode as {self}: {e}"));
        match self {
            ImageEncoding::Png => encode::png(rgba, width, height)
                .map(ImageData::png)
                .map_err(failed),
            ImageEncoding::Jpeg { quality } => encode::jpeg(rgba, width, height, quality)
                .map(ImageData::jpeg)
                .map_err(failed),
        }
    }

    /// What to ask the bridge for so that a frame arrives in this encoding and is sent on
    /// as it is (at the frame's own size; see [`FrameRequest::sized`] for another).
    pub fn frame_request(self) -> FrameRequest {
        match self {
            ImageEncoding::Png => FrameRequest::png(),
            ImageEncoding::Jpeg { quality } => FrameRequest::jpeg(quality),
        }
    }

    /// What to ask the bridge for so that a frame arrives as a model with this encoding is
    /// sent it: in this encoding, at `size` when the model's server would shrink it to that
    /// ([`crate::CoordinateContract::image_size`]), else at the frame's own size.
    pub fn model_form(self, size: Option<Size>) -> FrameRequest {
        self.frame_request().sized(size)
    }

    /// A frame the bridge holds, as a model with this encoding is sent it: asked of the
    /// bridge in this encoding (at `size`, when the model's server would shrink it to that),
    /// so the image is encoded once, next to the pixels, and sent on as it came. The error
    /// says which frame and why.
    pub async fn fetch(
        self,
        device: &Device,
        frame_id: &FrameId,
        size: Option<Size>,
    ) -> Result<ImageData, String> {
        let served = fetch_frame(device, frame_id, self.model_form(size)).await?;
        self.image_of(served).map_err(|e| e.to_string())
    }

    /// The image a bridge's [`Frame`] asked with [`Self::frame_request`] holds.
    pub fn image_of(self, frame: Frame) -> Result<ImageData, ModelError> {
        match frame.meta.format {
            ImageFormat::Png => Ok(ImageData::png(frame.bytes)),
            ImageFormat::Jpeg => Ok(ImageData::jpeg(frame.bytes)),
            ImageFormat::Rgba8 => {
                self.encode_rgba(&frame.bytes, frame.meta.width, frame.meta.height)
            }
            other => Err(ModelError::Image(format!(
                "the bridge sent a {other:?} frame; ask it for {self}"
            ))),
        }
    }

    /// Whether any image of `messages` is in another encoding.
    pub fn changes_any(self, messages: &[ChatMessage]) -> bool {
        messages
            .iter()
            .flat_map(|m| &m.content)
            .any(|part| match part {
                ContentPart::Image(image) => !self.accepts(image.mime),
                ContentPart::Text(_) => false,
            })
    }

    /// `messages` with every image in this encoding.
    pub fn encode_all(self, messages: &[ChatMessage]) -> Result<Vec<ChatMessage>, ModelError> {
        messages
            .iter()
            .map(|message| {
                let content = message
                    .content
                    .iter()
                    .map(|part| match part {
                        ContentPart::Image(image) => self.encode(image).map(ContentPart::Image),
                        text => Ok(text.clone()),
                    })
                    .collect::<Result<_, _>>()?;
                Ok(ChatMessage {
                    role: message.role,
                    content,
                })
            })
            .collect()
    }

    fn accepts(self, mime: ImageMime) -> bool {
        matches!(
            (self, mime),
            (ImageEncoding::Png, ImageMime::Png) | (ImageEncoding::Jpeg { .. }, ImageMime::Jpeg)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(width: u32, height: u32) -> ImageData {
        // A phone-like screen: bands of flat colour with some "text" rows.
        let img = image::RgbaImage::from_fn(width, height, |x, y| {
            let band = (y / 160) as u8;
            if y % 160 > 60 && y % 160 < 80 && (x / 7) % 3 != 0 {
                image::Rgba([20, 20, 20, 255])
            } else {
                image::Rgba([240 - band * 9, 240 - band * 5, 250, 255])
            }
        });
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png).unwrap();
        ImageData::png(out.into_inner())
    }

    #[test]
    fn names_parse_and_print_back() {
        for (text, want) in [
            ("png", ImageEncoding::Png),
            ("jpeg", ImageEncoding::Jpeg { quality: 80 }),
            ("JPEG:70", ImageEncoding::Jpeg { quality: 70 }),
            ("jpg:100", ImageEncoding::Jpeg { quality: 100 }),
        ] {
            let parsed: ImageEncoding = text.parse().unwrap();
            assert_eq!(parsed, want, "{text}");
            assert_eq!(parsed.to_string().parse::<ImageEncoding>().unwrap(), want);
        }
        for bad in ["webp", "jpeg:0", "jpeg:101", "jpeg:high", "png:9", ""] {
            let err = bad.parse::<ImageEncoding>().unwrap_err();
            assert!(err.contains("png, jpeg or jpeg:QUALITY"), "{bad}: {err}");
        }
    }

    #[test]
    fn jpeg_keeps_the_size_and_png_passes_through() {
        let original = png(1080, 2400);
        let jpeg = ImageEncoding::Jpeg { quality: 85 }
            .encode(&original)
            .unwrap();
        assert_eq!(jpeg.mime, ImageMime::Jpeg);
        let back = encode::decode(&jpeg.bytes).unwrap();
        assert_eq!((back.width, back.height), (1080, 2400));
        let same = ImageEncoding::Png.encode(&original).unwrap();
        assert_eq!(same, original);
        let png_again = ImageEncoding::Png.encode(&jpeg).unwrap();
        assert_eq!(png_again.mime, ImageMime::Png);
        // The colours survive the trip (the first band is a pale blue, not a green).
        let pixels = encode::decode(&png_again.bytes).unwrap();
        let first = &pixels.rgba[..4];
        assert!(
            first[0].abs_diff(240) < 8 && first[1].abs_diff(240) < 8 && first[2].abs_diff(250) < 8,
            "{first:?}"
        );
    }

    #[test]
    fn messages_change_only_when_an_image_needs_it() {
        let text_only = [ChatMessage::user("hello")];
        assert!(!ImageEncoding::default().changes_any(&text_only));
        let with_image = [ChatMessage::user_with_images("look", [png(64, 64)])];
        assert!(!ImageEncoding::Png.changes_any(&with_image));
        assert!(ImageEncoding::default().changes_any(&with_image));
        let sent = ImageEncoding::default().encode_all(&with_image).unwrap();
        assert!(matches!(
            &sent[0].content[1],
            ContentPart::Image(image) if image.mime == ImageMime::Jpeg
        ));
        assert_eq!(sent[0].content[0], with_image[0].content[0]);
        assert!(!ImageEncoding::default().changes_any(&sent));
    }

    #[test]
    fn a_broken_image_is_an_error_that_says_so() {
        let err = ImageEncoding::default()
            .encode(&ImageData::png(vec![1, 2, 3]))
            .unwrap_err();
        assert!(
            err.to_string().contains("cannot decode a image/png"),
            "{err}"
        );
    }
}
