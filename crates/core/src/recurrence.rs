//! Runtime recurrences (placeholder, being written).
