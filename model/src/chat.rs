//! Chat messages in the OpenAI wire format: text and images (as data URLs).

use base64::Engine as _;
use serde::ser::SerializeMap;
use serde::{Serialize, Serializer};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ChatRole {
    System,
    User,
    Assistant,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageMime {
    Png,
    Jpeg,
}

impl ImageMime {
    pub fn as_str(self) -> &'static str {
        match self {
            ImageMime::Png => "image/png",
            ImageMime::Jpeg => "image/jpeg",
        }
    }
}

/// An encoded image to show the model.
#[derive(Clone, PartialEq, Eq)]
pub struct ImageData {
    pub mime: ImageMime,
    pub bytes: Vec<u8>,
}

impl std::fmt::Debug for ImageData {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "ImageData({}, {} bytes)",
            self.mime.as_str(),
            self.bytes.len()
        )
    }
}

impl ImageData {
    pub fn png(bytes: Vec<u8>) -> Self {
        Self {
            mime: ImageMime::Png,
            bytes,
        }
    }

    pub fn jpeg(bytes: Vec<u8>) -> Self {
        Self {
            mime: ImageMime::Jpeg,
            bytes,
        }
    }

    /// `data:image/png;base64,...`
    pub fn data_url(&self) -> String {
        format!(
            "data:{};base64,{}",
            self.mime.as_str(),
            base64::engine::general_purpose::STANDARD.encode(&self.bytes)
        )
    }
}

/// One part of a message's content.
#[derive(Debug, Clone, PartialEq)]
pub enum ContentPart {
    Text(String),
    Image(ImageData),
}

impl Serialize for ContentPart {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(2))?;
        match self {
            ContentPart::Text(text) => {
                map.serialize_entry("type", "text")?;
                map.serialize_entry("text", text)?;
            }
            ContentPart::Image(image) => {
                map.serialize_entry("type", "image_url")?;
                map.serialize_entry("image_url", &serde_json::json!({ "url": image.data_url() }))?;
            }
        }
        map.end()
    }
}

/// One chat message. A message of a single text part is sent with a plain string content,
/// which every server accepts for every role.
#[derive(Debug, Clone, PartialEq)]
pub struct ChatMessage {
    pub role: ChatRole,
    pub content: Vec<ContentPart>,
}

impl Serialize for ChatMessage {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(2))?;
        map.serialize_entry("role", &self.role)?;
        match self.content.as_slice() {
            [ContentPart::Text(text)] => map.serialize_entry("content", text)?,
            parts => map.serialize_entry("content", parts)?,
        }
        map.end()
    }
}

impl ChatMessage {
    pub fn system(text: impl Into<String>) -> Self {
        Self {
            role: ChatRole::System,
            content: vec![ContentPart::Text(text.into())],
        }
    }

    pub fn user(text: impl Into<String>) -> Self {
        Self {
            role: ChatRole::User,
            content: vec![ContentPart::Text(text.into())],
        }
    }

    pub fn assistant(text: impl Into<String>) -> Self {
        Self {
            role: ChatRole::Assistant,
            content: vec![ContentPart::Text(text.into())],
        }
    }

    /// A user message of text followed by images, in order.
    pub fn user_with_images(
        text: impl Into<String>,
        images: impl IntoIterator<Item = ImageData>,
    ) -> Self {
        let mut content = vec![ContentPart::Text(text.into())];
        content.extend(images.into_iter().map(ContentPart::Image));
        Self {
            role: ChatRole::User,
            content,
        }
    }

    /// The text parts joined, for logs and tests.
    pub fn text(&self) -> String {
        self.content
            .iter()
            .filter_map(|p| match p {
                ContentPart::Text(t) => Some(t.as_str()),
                ContentPart::Image(_) => None,
            })
            .collect::<Vec<_>>()
            .join("\n")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_serialize_in_the_openai_shape() {
        let m = ChatMessage::user_with_images("look", [ImageData::png(vec![1, 2, 3])]);
        let v = serde_json::to_value(&m).unwrap();
        assert_eq!(v["role"], "user");
        assert_eq!(v["content"][0]["type"], "text");
        assert_eq!(v["content"][1]["type"], "image_url");
        assert_eq!(
            v["content"][1]["image_url"]["url"],
            "data:image/png;base64,AQID"
        );
        let v = serde_json::to_value(ChatMessage::system("hi")).unwrap();
        assert_eq!(v["content"], "hi");
    }
}
