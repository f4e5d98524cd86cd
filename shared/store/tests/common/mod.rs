//! Open options of the store's integration tests.

use journal_store::{Durability, OpenOptions, Recovery};

/// Refuse a journal that does not verify; appends flushed, not synced (fast).
pub fn fast() -> OpenOptions {
    OpenOptions {
        recovery: Recovery::Refuse,
        durability: Durability::ProcessCrash,
    }
}

/// An explicit repair: truncation at the last good record.
pub fn truncating() -> OpenOptions {
    OpenOptions {
        recovery: Recovery::TruncateAtLastGood,
        ..fast()
    }
}
