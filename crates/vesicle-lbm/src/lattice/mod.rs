//! Velocity sets. Only D2Q9 is used.
pub mod d2q9;
