//! STUB: the paint colour table (one place for it).
