//! Scene errors: what is wrong, and where (file, line, column) when the
//! problem is at a place in the scene file.

use std::fmt;
use std::path::{Path, PathBuf};

/// A problem with the scene or one of its assets. Always the user's input.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SceneError {
    pub path: PathBuf,
    /// 1-based line and column, when the problem is at a place in the file.
    pub position: Option<(usize, usize)>,
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.position {
            Some((line, col)) => write!(f, "{}:{line}:{col}: {}", self.path.display(), self.message),
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

impl std::error::Error for SceneError {}

/// Turns byte offsets of one file into `SceneError`s with line and column.
#[derive(Debug, Clone)]
pub struct Locator<'a> {
    pub path: &'a Path,
    pub text: &'a str,
}

impl Locator<'_> {
    /// 1-based (line, column) of a byte offset; columns count characters.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let col = self.text[line_start..offset].chars().count() + 1;
        (line, col)
    }

    pub fn at(&self, span: std::ops::Range<usize>, message: impl Into<String>) -> SceneError {
        SceneError {
            path: self.path.to_path_buf(),
            position: Some(self.line_col(span.start)),
            message: message.into(),
        }
    }

    pub fn whole(&self, message: impl Into<String>) -> SceneError {
        SceneError {
            path: self.path.to_path_buf(),
            position: None,
            message: message.into(),
        }
    }
}
