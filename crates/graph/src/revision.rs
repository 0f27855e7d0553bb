//! Hashes that are stored (a batch's journal keys, the pipeline cache's keys), so that they
//! must stay the same from one build to the next: `std`'s `DefaultHasher` may change its
//! algorithm in any Rust release, which would silently invalidate every journal and cache.

/// A revision of `parts`: blake3 over each part with its length before it (so that `("ab",
/// "c")` and `("a", "bc")` differ), the first eight bytes of the hash.
pub fn revision<'a>(parts: impl IntoIterator<Item = &'a [u8]>) -> u64 {
    let mut hasher = blake3::Hasher::new();
    for part in parts {
        hasher.update(&(part.len() as u64).to_le_bytes());
        hasher.update(part);
    }
    let hash = hasher.finalize();
    u64::from_le_bytes(
        hash.as_bytes()[..8]
            .try_into()
            .expect("a blake3 hash has 32 bytes"),
    )
}

#[cfg(test)]
mod tests {
    use super::revision;

    #[test]
    fn a_revision_is_blake3_of_the_length_prefixed_parts_and_tells_splits_apart() {
        // Computed independently: blake3 of 02 00 00 00 00 00 00 00 'a' 'b' 01 00 .. 00 'c'.
        let mut bytes = 2u64.to_le_bytes().to_vec();
        bytes.extend_from_slice(b"ab");
        bytes.extend_from_slice(&1u64.to_le_bytes());
        bytes.extend_from_slice(b"c");
        let expected = u64::from_le_bytes(blake3::hash(&bytes).as_bytes()[..8].try_into().unwrap());
        assert_eq!(revision([&b"ab"[..], b"c"]), expected);
        assert_ne!(revision([&b"ab"[..], b"c"]), revision([&b"a"[..], b"bc"]));
    }
}
