//! The model flags every role that calls a model shares, resolved with the environment and
//! the role's `[ROLE.model]` TOML table: flag > environment > file > default.

use crate::config::{ApiKey, FamilyChoice, ImageEncoding, ModelConfig};

/// Which model server a role calls.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ModelArgs {
    /// API root of an OpenAI-compatible server, e.g. http://127.0.0.1:8000/v1.
    #[arg(long = "model-url", env = "MOBILEUSE_MODEL_URL")]
    pub model_url: Option<String>,
    /// Model name as the server knows it, e.g. Qwen/Qwen2.5-VL-72B-Instruct.
    #[arg(long = "model", env = "MOBILEUSE_MODEL")]
    pub model: Option<String>,
    /// API key, sent as a bearer token (never logged).
    #[arg(long = "api-key", env = "MOBILEUSE_API_KEY", hide_env_values = true)]
    pub api_key: Option<String>,
    /// Model family (reply syntax and coordinates): auto, qwen2.5-vl, qwen3-vl, ui-tars,
    /// ui-tars-1.0, autoglm, function-calling, seed, normalized-1000 or pixels [default: auto,
    /// picked from the model's name].
    #[arg(long = "model-family", env = "MOBILEUSE_MODEL_FAMILY", value_parser = parse_family)]
    pub family: Option<FamilyFlag>,
    /// What images are sent as: png, jpeg or jpeg:QUALITY [default: jpeg:80].
    #[arg(long = "model-image", env = "MOBILEUSE_MODEL_IMAGE", value_parser = parse_image)]
    pub model_image: Option<ImageFlag>,
    /// Deadline of one HTTP attempt [default: 120000].
    #[arg(long = "model-timeout-ms", env = "MOBILEUSE_MODEL_TIMEOUT_MS")]
    pub timeout_ms: Option<u64>,
}

/// `--model-family` as given: empty (a variable set to nothing, as compose files do) means
/// not given, so it does not override the role's `[ROLE.model]` table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FamilyFlag(pub Option<FamilyChoice>);

fn parse_family(s: &str) -> Result<FamilyFlag, String> {
    unless_empty(s).map(FamilyFlag)
}

/// `--model-image` as given; empty means not given, as for [`FamilyFlag`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageFlag(pub Option<ImageEncoding>);

fn parse_image(s: &str) -> Result<ImageFlag, String> {
    unless_empty(s).map(ImageFlag)
}

/// A flag's value parsed, or `None` when it is empty (an empty variable from compose).
fn unless_empty<T: std::str::FromStr<Err = String>>(s: &str) -> Result<Option<T>, String> {
    if s.trim().is_empty() {
        return Ok(None);
    }
    s.parse().map(Some)
}

/// A flag's value unless it is empty.
fn given(value: &Option<String>) -> Option<&String> {
    value.as_ref().filter(|v| !v.trim().is_empty())
}

/// What to tell a user who has configured no model.
pub const HOW_TO_CONFIGURE: &str = "no model configured: set MOBILEUSE_MODEL_URL (an \
    OpenAI-compatible API root such as http://127.0.0.1:8000/v1) and MOBILEUSE_MODEL (the \
    model name), and MOBILEUSE_API_KEY if the server needs one; or pass --model-url/--model, \
    or put them in the [ROLE.model] table of the --config file";

impl ModelArgs {
    /// The role's model, or `None` when neither flags, environment nor file name a model.
    /// An empty flag or variable counts as not given.
    pub fn resolve(&self, file: Option<ModelConfig>) -> Option<ModelConfig> {
        let from_file = file.is_some();
        let mut config = file.unwrap_or_default();
        if let Some(url) = given(&self.model_url) {
            config.base_url = url.clone();
        }
        if let Some(model) = given(&self.model) {
            config.model = model.clone();
        }
        if let Some(key) = given(&self.api_key) {
            config.api_key = Some(ApiKey::new(key.clone()));
        }
        if let Some(FamilyFlag(Some(family))) = self.family {
            config.family = family;
        }
        if let Some(ImageFlag(Some(image))) = self.model_image {
            config.image = image;
        }
        if let Some(timeout_ms) = self.timeout_ms {
            config.timeout_ms = timeout_ms;
        }
        let named = !config.model.trim().is_empty();
        let located = given(&self.model_url).is_some() || from_file;
        (named && located).then_some(config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ModelFamily;

    #[test]
    fn nothing_set_is_none() {
        assert!(ModelArgs::default().resolve(None).is_none());
    }

    #[test]
    fn flags_override_the_file() {
        let mut file = ModelConfig::new("http://file/v1", "file-model");
        file.family = ModelFamily::Qwen3Vl.into();
        let args = ModelArgs {
            model: Some("flag-model".into()),
            ..Default::default()
        };
        let config = args.resolve(Some(file)).unwrap();
        assert_eq!(config.base_url, "http://file/v1");
        assert_eq!(config.model, "flag-model");
        assert_eq!(config.family, FamilyChoice::Fixed(ModelFamily::Qwen3Vl));
    }

    #[test]
    fn empty_variables_do_not_clobber_the_file() {
        let mut file = ModelConfig::new("http://file/v1", "file-model");
        file.family = ModelFamily::UiTars.into();
        let args = ModelArgs {
            model_url: Some(String::new()),
            model: Some(" ".into()),
            api_key: Some(String::new()),
            family: Some(parse_family("").unwrap()),
            ..Default::default()
        };
        let config = args.resolve(Some(file)).unwrap();
        assert_eq!(config.base_url, "http://file/v1");
        assert_eq!(config.model, "file-model");
        assert_eq!(config.api_key, None);
        assert_eq!(config.family, FamilyChoice::Fixed(ModelFamily::UiTars));
        // With no file, empty variables name no model.
        assert!(args.resolve(None).is_none());
    }

    #[test]
    fn url_and_model_from_flags_suffice() {
        let args = ModelArgs {
            model_url: Some("http://127.0.0.1:8000/v1".into()),
            model: Some("m".into()),
            api_key: Some("sk-secret".into()),
            ..Default::default()
        };
        let config = args.resolve(None).unwrap();
        assert!(!format!("{config:?}").contains("sk-secret"));
    }
}
