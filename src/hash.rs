//! FNV-1a, 64 bits: the one hash of checkpoint checksums, network ids and
//! island seeds (stable across releases and machines).

/// FNV-1a, 64 bits, of a text.
pub(crate) fn fnv1a(text: &str) -> u64 {
    let mut h = Fnv1a::new();
    h.update(text.as_bytes());
    h.value()
}

/// FNV-1a, 64 bits, fed in pieces: the hash of their concatenation. Its
/// state is its value, so a hash can be stored and continued later.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Fnv1a {
        Fnv1a::new()
    }
}

impl Fnv1a {
    pub(crate) const fn new() -> Fnv1a {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }

    /// Continues a hash from its stored value.
    #[cfg(test)]
    pub(crate) const fn from_value(v: u64) -> Fnv1a {
        Fnv1a(v)
    }

    pub(crate) fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    pub(crate) fn value(&self) -> u64 {
        self.0
    }

    /// 16 hex digits.
    pub(crate) fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn fnv1a_matches_the_published_test_vectors() {
        assert_eq!(super::fnv1a(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(super::fnv1a("a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(super::fnv1a("foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn a_hash_fed_in_pieces_and_continued_is_the_hash_of_the_whole() {
        let mut h = super::Fnv1a::new();
        h.update(b"foo");
        let mut h = super::Fnv1a::from_value(h.value());
        h.update(b"bar");
        assert_eq!(h.value(), super::fnv1a("foobar"));
        assert_eq!(h.hex(), "85944171f73967e8");
    }
}
