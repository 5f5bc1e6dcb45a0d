//! What a drawing the font cannot make says.

use thiserror::Error;

/// A text or shape the font has no strokes for, named.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FontError {
    /// A glyph the stroke font does not have.
    #[error("the stroke font has no glyph for {0:?} (it has A–Z, 0–9 and space)")]
    UnknownGlyph(char),
    /// Nothing to write.
    #[error("the text to write is empty")]
    EmptyText,
    /// A shape the study does not have.
    #[error("unknown shape `{0}` (known: circle, circle-1, circle-2, line-1 … line-5)")]
    UnknownShape(String),
}
