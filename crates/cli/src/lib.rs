//! The command line's pure parts, as a library so that the fuzz harness can reach them:
//! the parsers of the values typed after flags, and `batch`'s templates and patterns.

pub mod parse;
pub mod pattern;
