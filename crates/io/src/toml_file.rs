//! Reading the daemon's and the session's TOML files: a parse or type error names the
//! dotted key it is about (`key `watchdog.ramp`: invalid type ...`).

use serde::de::DeserializeOwned;

/// Why a TOML file was refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TomlError {
    /// Not TOML: `line L, column C: <the parser's message>` (one line).
    Syntax(String),
    /// A key has the wrong type or value, or is unknown.
    Key {
        /// Dotted path of the key (`watchdog.ramp_ms`, `phase[1].gain`).
        key: String,
        /// What is wrong with it.
        message: String,
    },
}

impl TomlError {
    /// The dotted key the error is about (`None` for a syntax error).
    pub fn key(&self) -> Option<&str> {
        match self {
            TomlError::Syntax(_) => None,
            TomlError::Key { key, .. } => Some(key),
        }
    }
}

impl core::fmt::Display for TomlError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            TomlError::Syntax(m) => f.write_str(m),
            TomlError::Key { key, message } => write!(f, "key `{key}`: {message}"),
        }
    }
}

impl std::error::Error for TomlError {}

/// The configuration readers of the applications (daemon, session) report errors as text.
impl From<TomlError> for String {
    fn from(e: TomlError) -> Self {
        e.to_string()
    }
}

/// The parser's message as one line (its `Display` adds a multi-line source snippet).
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// Parses `text` into `T`; errors name the key, each in one line.
pub fn parse<T: DeserializeOwned>(text: &str) -> Result<T, TomlError> {
    let de = toml::Deserializer::parse(text).map_err(|e| {
        let msg = one_line(e.message());
        TomlError::Syntax(match e.span() {
            Some(span) => {
                let before = &text[..span.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                format!("TOML syntax, line {line}, column {column}: {msg}")
            }
            None => format!("TOML syntax: {msg}"),
        })
    })?;
    serde_path_to_error::deserialize(de).map_err(|e| TomlError::Key {
        key: e.path().to_string(),
        message: one_line(e.inner().message()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[allow(dead_code)]
    struct File {
        watchdog: Watchdog,
    }
    #[derive(Debug, serde::Deserialize)]
    #[allow(dead_code)]
    struct Watchdog {
        ramp_ms: f64,
    }

    #[test]
    fn errors_name_the_key_or_the_syntax() {
        let e = parse::<File>("[watchdog]\nramp_ms = \"x\"\n").unwrap_err();
        assert_eq!(e.key(), Some("watchdog.ramp_ms"));
        let text = e.to_string();
        assert!(text.starts_with("key `watchdog.ramp_ms`: "), "{text}");
        assert_eq!(String::from(e.clone()), text);
        assert!(!text.contains('\n'), "{text}");
        let e = parse::<File>("[watchdog\n").unwrap_err();
        assert!(matches!(e, TomlError::Syntax(_)) && e.key().is_none());
        let text = e.to_string();
        assert!(
            text.starts_with("TOML syntax, line 1, column ") && !text.contains('\n'),
            "{text}"
        );
        let e = parse::<File>("[watchdog]\nramp_ms = [1, 2]\n").unwrap_err();
        assert!(!e.to_string().contains('\n'), "{e}");
        assert!(parse::<File>("[watchdog]\nramp_ms = 2.0\n").is_ok());
    }
}
