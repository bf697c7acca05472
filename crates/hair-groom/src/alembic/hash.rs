//! The two hashes an Alembic (Ogawa) file carries.
//!
//! - Every stored sample starts with a 16-byte *digest*: MurmurHash3 x64-128 (seed 0) of the
//!   sample's bytes, as the two little-endian 64-bit words `h1, h2`. Readers use it as a cache
//!   and instancing key (Arnold's Alembic procedural instances shapes whose `P` keys match), so it
//!   must be the real hash of the bytes, not a placeholder.
//! - Object and property hashes (what `getPropertiesHash` / `getChildrenHash` return) are
//!   SpookyHash V2 128-bit (seeds 0, 0) over header bytes and child hashes.
//!
//! Both are written here from the published algorithms (Austin Appleby's MurmurHash3, public
//! domain; Bob Jenkins' SpookyHash V2, public domain) rather than taken from a crate: the Alembic
//! layer needs the exact 128-bit variants with their word order, and SpookyHash V2 has no
//! maintained crate on crates.io.

/// MurmurHash3 x64-128 with seed 0, returned as `[h1, h2]` (little-endian words on disk).
pub fn murmur3_x64_128(data: &[u8]) -> [u64; 2] {
    const C1: u64 = 0x87c3_7b91_1142_53d5;
    const C2: u64 = 0x4cf5_ad43_2745_937f;
    let mut h1: u64 = 0;
    let mut h2: u64 = 0;
    let nblocks = data.len() / 16;
    for block in data.chunks_exact(16) {
        let mut k1 = u64::from_le_bytes(block[0..8].try_into().expect("16-byte block"));
        let mut k2 = u64::from_le_bytes(block[8..16].try_into().expect("16-byte block"));
        k1 = k1.wrapping_mul(C1).rotate_left(31).wrapping_mul(C2);
        h1 ^= k1;
        h1 = h1
            .rotate_left(27)
            .wrapping_add(h2)
            .wrapping_mul(5)
            .wrapping_add(0x52dc_e729);
        k2 = k2.wrapping_mul(C2).rotate_left(33).wrapping_mul(C1);
        h2 ^= k2;
        h2 = h2
            .rotate_left(31)
            .wrapping_add(h1)
            .wrapping_mul(5)
            .wrapping_add(0x3849_5ab5);
    }
    let tail = &data[nblocks * 16..];
    let mut k1: u64 = 0;
    let mut k2: u64 = 0;
    for (i, &b) in tail.iter().enumerate().rev() {
        if i >= 8 {
            k2 ^= u64::from(b) << ((i - 8) * 8);
        } else {
            k1 ^= u64::from(b) << (i * 8);
        }
    }
    if tail.len() > 8 {
        k2 = k2.wrapping_mul(C2).rotate_left(33).wrapping_mul(C1);
        h2 ^= k2;
    }
    if !tail.is_empty() {
        k1 = k1.wrapping_mul(C1).rotate_left(31).wrapping_mul(C2);
        h1 ^= k1;
    }
    let len = data.len() as u64;
    h1 ^= len;
    h2 ^= len;
    h1 = h1.wrapping_add(h2);
    h2 = h2.wrapping_add(h1);
    h1 = fmix64(h1);
    h2 = fmix64(h2);
    h1 = h1.wrapping_add(h2);
    h2 = h2.wrapping_add(h1);
    [h1, h2]
}

fn fmix64(mut k: u64) -> u64 {
    k ^= k >> 33;
    k = k.wrapping_mul(0xff51_afd7_ed55_8ccd);
    k ^= k >> 33;
    k = k.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    k ^= k >> 33;
    k
}

const SC_NUM_VARS: usize = 12;
const SC_BLOCK_SIZE: usize = SC_NUM_VARS * 8;
const SC_BUF_SIZE: usize = 2 * SC_BLOCK_SIZE;
const SC_CONST: u64 = 0xdead_beef_dead_beef;

/// SpookyHash V2 128-bit of `data` with seeds `(0, 0)`, as `[hash1, hash2]`.
///
/// Equal to Alembic's streaming `Init(0, 0)`, `Update`…, `Final` over the concatenated bytes.
pub fn spooky_128(data: &[u8]) -> [u64; 2] {
    if data.len() < SC_BUF_SIZE {
        return spooky_short(data, 0, 0);
    }
    let mut h = [0u64; 12];
    for i in 0..4 {
        h[3 * i] = 0;
        h[3 * i + 1] = 0;
        h[3 * i + 2] = SC_CONST;
    }
    let full = data.len() / SC_BLOCK_SIZE;
    let mut words = [0u64; 12];
    for block in data.chunks_exact(SC_BLOCK_SIZE).take(full) {
        read_words(block, &mut words);
        spooky_mix(&words, &mut h);
    }
    let rest = &data[full * SC_BLOCK_SIZE..];
    let mut buf = [0u8; SC_BLOCK_SIZE];
    buf[..rest.len()].copy_from_slice(rest);
    buf[SC_BLOCK_SIZE - 1] = rest.len() as u8;
    read_words(&buf, &mut words);
    spooky_end(&words, &mut h);
    [h[0], h[1]]
}

fn read_words(bytes: &[u8], out: &mut [u64; 12]) {
    for (w, chunk) in out.iter_mut().zip(bytes.chunks_exact(8)) {
        *w = u64::from_le_bytes(chunk.try_into().expect("8-byte chunk"));
    }
}

fn le_u64(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes in range"))
}

fn le_u32(b: &[u8], at: usize) -> u64 {
    u64::from(u32::from_le_bytes(
        b[at..at + 4].try_into().expect("4 bytes in range"),
    ))
}

fn spooky_short(msg: &[u8], seed1: u64, seed2: u64) -> [u64; 2] {
    let length = msg.len();
    let mut remainder = length % 32;
    let (mut a, mut b, mut c, mut d) = (seed1, seed2, SC_CONST, SC_CONST);
    let mut p = 0usize;
    if length > 15 {
        for _ in 0..length / 32 {
            c = c.wrapping_add(le_u64(msg, p));
            d = d.wrapping_add(le_u64(msg, p + 8));
            short_mix(&mut a, &mut b, &mut c, &mut d);
            a = a.wrapping_add(le_u64(msg, p + 16));
            b = b.wrapping_add(le_u64(msg, p + 24));
            p += 32;
        }
        if remainder >= 16 {
            c = c.wrapping_add(le_u64(msg, p));
            d = d.wrapping_add(le_u64(msg, p + 8));
            short_mix(&mut a, &mut b, &mut c, &mut d);
            p += 16;
            remainder -= 16;
        }
    }
    d = d.wrapping_add((length as u64) << 56);
    let t = &msg[p..];
    let byte = |i: usize| u64::from(t[i]);
    match remainder {
        12..=15 => {
            for i in (12..remainder).rev() {
                d = d.wrapping_add(byte(i) << ((i - 8) * 8));
            }
            d = d.wrapping_add(le_u32(t, 8));
            c = c.wrapping_add(le_u64(t, 0));
        }
        8..=11 => {
            for i in (8..remainder).rev() {
                d = d.wrapping_add(byte(i) << ((i - 8) * 8));
            }
            c = c.wrapping_add(le_u64(t, 0));
        }
        4..=7 => {
            for i in (4..remainder).rev() {
                c = c.wrapping_add(byte(i) << (i * 8));
            }
            c = c.wrapping_add(le_u32(t, 0));
        }
        1..=3 => {
            for i in (0..remainder).rev() {
                c = c.wrapping_add(byte(i) << (i * 8));
            }
        }
        _ => {
            c = c.wrapping_add(SC_CONST);
            d = d.wrapping_add(SC_CONST);
        }
    }
    short_end(&mut a, &mut b, &mut c, &mut d);
    [a, b]
}

fn short_mix(h0: &mut u64, h1: &mut u64, h2: &mut u64, h3: &mut u64) {
    macro_rules! step {
        ($x:ident, $r:expr, $y:ident, $z:ident) => {
            *$x = $x.rotate_left($r);
            *$x = $x.wrapping_add(*$y);
            *$z ^= *$x;
        };
    }
    step!(h2, 50, h3, h0);
    step!(h3, 52, h0, h1);
    step!(h0, 30, h1, h2);
    step!(h1, 41, h2, h3);
    step!(h2, 54, h3, h0);
    step!(h3, 48, h0, h1);
    step!(h0, 38, h1, h2);
    step!(h1, 37, h2, h3);
    step!(h2, 62, h3, h0);
    step!(h3, 34, h0, h1);
    step!(h0, 5, h1, h2);
    step!(h1, 36, h2, h3);
}

fn short_end(h0: &mut u64, h1: &mut u64, h2: &mut u64, h3: &mut u64) {
    macro_rules! step {
        ($x:ident, $y:ident, $r:expr) => {
            *$x ^= *$y;
            *$y = $y.rotate_left($r);
            *$x = $x.wrapping_add(*$y);
        };
    }
    step!(h3, h2, 15);
    step!(h0, h3, 52);
    step!(h1, h0, 26);
    step!(h2, h1, 51);
    step!(h3, h2, 28);
    step!(h0, h3, 9);
    step!(h1, h0, 47);
    step!(h2, h1, 54);
    step!(h3, h2, 32);
    step!(h0, h3, 25);
    step!(h1, h0, 63);
}

fn spooky_mix(data: &[u64; 12], s: &mut [u64; 12]) {
    const ROT: [u32; 12] = [11, 32, 43, 31, 17, 28, 39, 57, 55, 54, 22, 46];
    for i in 0..12 {
        s[i] = s[i].wrapping_add(data[i]);
        s[(i + 2) % 12] ^= s[(i + 10) % 12];
        s[(i + 11) % 12] ^= s[i];
        s[i] = s[i].rotate_left(ROT[i]);
        s[(i + 11) % 12] = s[(i + 11) % 12].wrapping_add(s[(i + 1) % 12]);
    }
}

fn spooky_end_partial(h: &mut [u64; 12]) {
    const ROT: [u32; 12] = [44, 15, 34, 21, 38, 33, 10, 13, 38, 53, 42, 54];
    // Step k: h[k-1] += h[k+1]; h[k+2] ^= h[k-1]; h[k+1] = rot(h[k+1], ROT[k]) (indices mod 12).
    for (k, rot) in ROT.iter().enumerate() {
        let a = (k + 11) % 12;
        let b = (k + 1) % 12;
        let c = (k + 2) % 12;
        h[a] = h[a].wrapping_add(h[b]);
        h[c] ^= h[a];
        h[b] = h[b].rotate_left(*rot);
    }
}

fn spooky_end(data: &[u64; 12], h: &mut [u64; 12]) {
    for i in 0..12 {
        h[i] = h[i].wrapping_add(data[i]);
    }
    spooky_end_partial(h);
    spooky_end_partial(h);
    spooky_end_partial(h);
}

/// Bytes of a list of 128-bit hashes as Alembic lays them out (`[h1, h2]` little-endian each).
pub fn hashes_to_bytes(hashes: &[[u64; 2]]) -> Vec<u8> {
    let mut out = Vec::with_capacity(hashes.len() * 16);
    for h in hashes {
        out.extend_from_slice(&h[0].to_le_bytes());
        out.extend_from_slice(&h[1].to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn murmur3_known_vectors() {
        assert_eq!(murmur3_x64_128(b""), [0, 0]);
        // The widely published x64-128 vector (seed 0).
        let h = murmur3_x64_128(b"The quick brown fox jumps over the lazy dog");
        assert_eq!(h, [0xe34b_bc7b_bc07_1b6c, 0x7a43_3ca9_c49a_9347]);
    }
}
