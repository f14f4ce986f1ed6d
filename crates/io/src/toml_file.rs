//! Reading the daemon's and the session's TOML files: a parse or type error names the
//! dotted key it is about (`key `watchdog.ramp`: invalid type ...`).

use serde::de::DeserializeOwned;

/// Parses `text` into `T`; errors name the key.
pub fn parse<T: DeserializeOwned>(text: &str) -> Result<T, String> {
    let de = toml::Deserializer::parse(text).map_err(|e| e.to_string())?;
    serde_path_to_error::deserialize(de).map_err(|e| format!("key `{}`: {}", e.path(), e.inner()))
}
