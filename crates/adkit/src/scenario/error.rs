//! [`ScenarioError`], and the helpers that write its messages: numbers
//! through [`format_number`], user strings through `show_text`.

/// Everything that can be wrong with a scenario. Each message is one line and
/// names the file, the key path, the value and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// The file is not valid TOML.
    #[error("{origin}:{line}:{column}: TOML syntax error: {message}")]
    Syntax {
        /// File name.
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Parser message.
        message: String,
    },
    /// A key the schema does not have.
    #[error("{origin}{at}: unknown key `{}`{hint}", cut(key_path))]
    UnknownKey {
        /// File name.
        origin: String,
        /// `:line:column` where known, else empty.
        at: String,
        /// Full dotted path of the key.
        key_path: String,
        /// ` (did you mean `x`?)`, or the allowed keys.
        hint: String,
    },
    /// A key with the wrong type, or a required key that is missing.
    #[error("{origin}{at}: `{}`: {}", cut(key_path), cut_message(message))]
    Schema {
        /// File name.
        origin: String,
        /// `:line:column` where known, else empty.
        at: String,
        /// Dotted key path.
        key_path: String,
        /// What is wrong.
        message: String,
    },
    /// A required key that is absent.
    #[error("{origin}{at}: `{}` is missing: {why}", cut(key_path))]
    Missing {
        /// File name.
        origin: String,
        /// `:line:column` of the enclosing table where known, else empty.
        at: String,
        /// Dotted path of the missing key.
        key_path: String,
        /// What it is required with, or what to give instead.
        why: String,
    },
    /// A value outside what is allowed.
    #[error("{origin}: `{}` = {}: {allowed}", cut(key_path), cut(value))]
    Invalid {
        /// File name.
        origin: String,
        /// Dotted key path.
        key_path: String,
        /// The offending value as written.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The input cannot be read or is too large to parse (a file that is
    /// not regular, over its size cap, or with too many tables).
    #[error("{0}")]
    Input(#[from] crate::io::input::InputFileError),
    /// A `--set key.path=value` that cannot be applied.
    #[error("--set {}: {}", cut(spec), cut_message(message))]
    Override {
        /// The override as given.
        spec: String,
        /// What is wrong.
        message: String,
    },
}

impl ScenarioError {
    /// The message without the file name and position: what a `--set`
    /// error quotes, and what two errors are compared by.
    pub(super) fn detail(&self) -> String {
        match self {
            ScenarioError::Syntax {
                line,
                column,
                message,
                ..
            } => format!("{line}:{column}: TOML syntax error: {message}"),
            ScenarioError::UnknownKey { key_path, hint, .. } => {
                format!("the scenario has no key `{key_path}`{hint}")
            }
            ScenarioError::Schema {
                key_path, message, ..
            } => format!("`{key_path}`: {message}"),
            ScenarioError::Missing { key_path, why, .. } => {
                format!("`{key_path}` is missing: {why}")
            }
            ScenarioError::Invalid {
                key_path,
                value,
                allowed,
                ..
            } => format!("`{key_path}` = {value}: {allowed}"),
            ScenarioError::Override { spec, message } => format!("--set {spec}: {message}"),
            ScenarioError::Input(e) => e.to_string(),
        }
    }

    /// The same error without a `:line:column` (which may point into the
    /// document with overrides applied rather than into the file).
    pub(super) fn without_position(mut self) -> Self {
        match &mut self {
            ScenarioError::UnknownKey { at, .. }
            | ScenarioError::Schema { at, .. }
            | ScenarioError::Missing { at, .. } => at.clear(),
            _ => {}
        }
        self
    }
}

/// Formats a number for a message: as written below a million (and from
/// 1e-4 up), in scientific notation otherwise, so that 1e308 reads `1e308`
/// and not as 309 digits. Every error message that echoes a number uses it.
pub fn format_number(v: f64) -> String {
    let a = v.abs();
    if v.is_finite() && a != 0.0 && !(1e-4..1e6).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A value echoed in an error message; numbers go through [`format_number`].
pub(super) trait Echo {
    /// The value as a message shows it.
    fn echo(&self) -> String;
}

impl Echo for f64 {
    fn echo(&self) -> String {
        format_number(*self)
    }
}

macro_rules! echo_display {
    ($($t:ty),*) => {$(
        impl Echo for $t {
            fn echo(&self) -> String {
                self.to_string()
            }
        }
    )*};
}
echo_display!(u32, u64, usize, i32, i64, str, String);

impl<T: Echo + ?Sized> Echo for &T {
    fn echo(&self) -> String {
        (**self).echo()
    }
}

pub use crate::message::show_text;

/// A key path, value or `--set` as a message shows it: control characters
/// escaped and cut after 200 characters (the helpers that build the values
/// cut them shorter; this is the guard for every field).
fn cut(s: &str) -> String {
    crate::message::show_unquoted(s, 200)
}

/// A message part built from several values, cut after 600 characters.
fn cut_message(s: &str) -> String {
    crate::message::show_unquoted(s, 600)
}
