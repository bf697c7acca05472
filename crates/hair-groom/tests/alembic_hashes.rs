//! The hashes Alembic stores, checked against published test vectors.

use hair_groom::alembic::hash::{murmur3_x64_128, spooky_128};

/// Bob Jenkins' SpookyHash V2 `TestResults` table (testspooky.cpp, public domain): `Hash32` with
/// seed 0 of the first `i` bytes of `buf[k] = k + 128`. `Hash32` is the low 32 bits of `hash1` of
/// the 128-bit hash with both seeds 0. Indices ≥ 192 take the long (block) path.
#[test]
fn spooky_v2_matches_jenkins_test_vectors() {
    let expected: [(usize, u32); 12] = [
        (0, 0x6bf50919),
        (1, 0x70de1d26),
        (2, 0xa2b37298),
        (3, 0x35bc5fbf),
        (4, 0x8223b279),
        (8, 0xee193982),
        (31, 0x027bca7c),
        (192, 0x77e012bd),
        (193, 0x2d05114c),
        (255, 0x2f40ee0b),
        (300, 0x37e2b1da),
        (511, 0xcc1c8250),
    ];
    let buf: Vec<u8> = (0..512).map(|k| (k + 128) as u8).collect();
    for (len, want) in expected {
        let h = spooky_128(&buf[..len]);
        assert_eq!(h[0] as u32, want, "SpookyHash V2 of {len} bytes");
    }
}

#[test]
fn murmur3_x64_128_matches_published_vectors() {
    assert_eq!(murmur3_x64_128(b""), [0, 0]);
    assert_eq!(
        murmur3_x64_128(b"The quick brown fox jumps over the lazy dog"),
        [0xe34b_bc7b_bc07_1b6c, 0x7a43_3ca9_c49a_9347]
    );
    // Every tail length 0..=16 mixes differently.
    let data: Vec<u8> = (0u8..33).collect();
    let hs: Vec<[u64; 2]> = (0..=32).map(|n| murmur3_x64_128(&data[..n])).collect();
    for i in 0..hs.len() {
        for j in 0..i {
            assert_ne!(hs[i], hs[j], "lengths {i} and {j} collide");
        }
    }
}
