//! η(Λ) curves from a sweep's points (filled in by the API issue).
