//! Quantised weight matrices as read from the GGUF (Q4_1 and Q8_0 blocks of 32), activations
//! quantised to 8 bits per block, and the block dot products in portable Rust. The AVX2 forms
//! of the same products are in `simd.rs`; both give the same sums up to float rounding.

/// Weights and activations are quantised in blocks of this many values.
pub const BLOCK: usize = 32;

pub use half::f16;

/// How the blocks of a weight matrix store their 32 values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `d * q + m`, `q` in 0..16, two per byte: element `j` in the low nibble of byte `j`,
    /// element `j + 16` in its high nibble (ggml's `block_q4_1`).
    Q4_1,
    /// `d * q`, `q` a signed byte (ggml's `block_q8_0`).
    Q8_0,
}

impl Kind {
    /// Bytes one block takes in a GGUF file.
    pub fn file_block_bytes(self) -> usize {
        match self {
            Kind::Q4_1 => 4 + BLOCK / 2,
            Kind::Q8_0 => 2 + BLOCK,
        }
    }
}

/// A row-major matrix `[rows, cols]` of quantised blocks: the scales as stored (f16, in their
/// own arrays so that eight are read at once), the quantised values after them.
#[derive(Clone, Debug)]
pub struct QMatrix {
    pub kind: Kind,
    pub rows: usize,
    pub cols: usize,
    /// Per block: the scale `d`.
    pub d: Vec<f16>,
    /// Per block: the offset `m` (Q4_1 only; empty for Q8_0).
    pub m: Vec<f16>,
    /// Per block: 16 bytes of nibbles (Q4_1) or 32 signed bytes (Q8_0), stored as bytes.
    pub qs: Vec<u8>,
}

/// Why a stored matrix cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum QuantError {
    #[error("a row of {0} values is not a whole number of blocks of 32")]
    Ragged(usize),
    #[error("{got} bytes of data where {rows}×{cols} values need {want}")]
    Size {
        rows: usize,
        cols: usize,
        got: usize,
        want: usize,
    },
    #[error("matrices with {0} and {1} columns cannot be stacked")]
    Columns(usize, usize),
}

impl QMatrix {
    /// Blocks in one row.
    pub fn row_blocks(&self) -> usize {
        self.cols / BLOCK
    }

    /// Bytes of `qs` per block.
    pub fn qs_bytes(&self) -> usize {
        match self.kind {
            Kind::Q4_1 => BLOCK / 2,
            Kind::Q8_0 => BLOCK,
        }
    }

    /// Parses the blocks of a GGUF tensor (ggml layout, little-endian f16 scales).
    pub fn from_file_bytes(
        kind: Kind,
        rows: usize,
        cols: usize,
        bytes: &[u8],
    ) -> Result<Self, QuantError> {
        if !cols.is_multiple_of(BLOCK) {
            return Err(QuantError::Ragged(cols));
        }
        let blocks = rows * cols / BLOCK;
        let want = blocks * kind.file_block_bytes();
        if bytes.len() != want {
            return Err(QuantError::Size {
                rows,
                cols,
                got: bytes.len(),
                want,
            });
        }
        let half = |b: &[u8]| f16::from_le_bytes([b[0], b[1]]);
        let mut out = QMatrix {
            kind,
            rows,
            cols,
            d: Vec::with_capacity(blocks),
            m: Vec::new(),
            qs: Vec::with_capacity(blocks * BLOCK),
        };
        for b in bytes.chunks_exact(kind.file_block_bytes()) {
            out.d.push(half(&b[0..2]));
            match kind {
                Kind::Q4_1 => {
                    out.m.push(half(&b[2..4]));
                    out.qs.extend_from_slice(&b[4..]);
                }
                Kind::Q8_0 => out.qs.extend_from_slice(&b[2..]),
            }
        }
        Ok(out)
    }

    /// Stacks matrices with the same columns and kind along the rows (fused q/k/v, gate/up).
    pub fn stack(parts: Vec<QMatrix>) -> Result<Self, QuantError> {
        let mut parts = parts.into_iter();
        let Some(mut out) = parts.next() else {
            return Err(QuantError::Ragged(0));
        };
        for p in parts {
            if p.cols != out.cols || p.kind != out.kind {
                return Err(QuantError::Columns(out.cols, p.cols));
            }
            out.rows += p.rows;
            out.d.extend(p.d);
            out.m.extend(p.m);
            out.qs.extend(p.qs);
        }
        Ok(out)
    }

    /// Row `r` as f32 values.
    pub fn dequantize_row(&self, r: usize, out: &mut [f32]) {
        let nb = self.row_blocks();
        let qb = self.qs_bytes();
        for (b, chunk) in out.chunks_exact_mut(BLOCK).enumerate().take(nb) {
            let i = r * nb + b;
            let qs = &self.qs[i * qb..(i + 1) * qb];
            let d = self.d[i].to_f32();
            match self.kind {
                Kind::Q4_1 => {
                    let m = self.m[i].to_f32();
                    for j in 0..BLOCK / 2 {
                        chunk[j] = d * f32::from(qs[j] & 0x0F) + m;
                        chunk[j + BLOCK / 2] = d * f32::from(qs[j] >> 4) + m;
                    }
                }
                Kind::Q8_0 => {
                    for (o, &q) in chunk.iter_mut().zip(qs) {
                        *o = d * f32::from(q as i8);
                    }
                }
            }
        }
    }

    /// Quantises f32 rows to Q4_1 as ggml does (per block: minimum and step over 15 levels);
    /// used by tests and by callers that build small models.
    pub fn quantize_q4_1(rows: usize, cols: usize, x: &[f32]) -> Result<Self, QuantError> {
        if !cols.is_multiple_of(BLOCK) {
            return Err(QuantError::Ragged(cols));
        }
        if x.len() != rows * cols {
            return Err(QuantError::Size {
                rows,
                cols,
                got: x.len(),
                want: rows * cols,
            });
        }
        let blocks = rows * cols / BLOCK;
        let mut out = QMatrix {
            kind: Kind::Q4_1,
            rows,
            cols,
            d: Vec::with_capacity(blocks),
            m: Vec::with_capacity(blocks),
            qs: Vec::with_capacity(blocks * BLOCK / 2),
        };
        for block in x.chunks_exact(BLOCK) {
            let min = block.iter().copied().fold(f32::INFINITY, f32::min);
            let max = block.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let d = (max - min) / 15.0;
            let inv = if d > 0.0 { 1.0 / d } else { 0.0 };
            // Scales are stored as f16, as in files; levels are counted from the rounded minimum.
            let (d, min) = (f16::from_f32(d), f16::from_f32(min));
            let from = min.to_f32();
            let q = |v: f32| (((v - from) * inv + 0.5).max(0.0) as u8).min(15);
            out.d.push(d);
            out.m.push(min);
            for j in 0..BLOCK / 2 {
                out.qs.push(q(block[j]) | (q(block[j + BLOCK / 2]) << 4));
            }
        }
        Ok(out)
    }
}

/// Rows of activations quantised to signed bytes per block of 32, with the block's scale and
/// `d * Σq` (what a Q4_1 row's offsets multiply).
#[derive(Clone, Debug, Default)]
pub struct QActs {
    pub rows: usize,
    pub cols: usize,
    pub d: Vec<f32>,
    pub s: Vec<f32>,
    pub qs: Vec<i8>,
}

impl QActs {
    /// Quantises `rows` rows of `cols` values (reusing this buffer's storage).
    pub fn quantize(&mut self, x: &[f32], rows: usize, cols: usize) {
        debug_assert_eq!(x.len(), rows * cols);
        debug_assert!(cols.is_multiple_of(BLOCK));
        self.rows = rows;
        self.cols = cols;
        self.d.clear();
        self.s.clear();
        self.qs.clear();
        for block in x.chunks_exact(BLOCK) {
            let amax = block.iter().fold(0f32, |a, v| a.max(v.abs()));
            let d = amax / 127.0;
            let inv = if d > 0.0 { 1.0 / d } else { 0.0 };
            let mut sum = 0i32;
            for &v in block {
                let q = (v * inv).round() as i8;
                sum += i32::from(q);
                self.qs.push(q);
            }
            self.d.push(d);
            self.s.push(d * sum as f32);
        }
    }

    pub fn row_blocks(&self) -> usize {
        self.cols / BLOCK
    }
}

/// `Σ_b d_w d_a Σ_j q_w q_a + m_w s_a` over the blocks `wb..wb+n` of `w` and `ab..ab+n` of
/// `a` (Q4_1 weights).
pub fn dot_q4_1(w: &QMatrix, wb: usize, a: &QActs, ab: usize, n: usize) -> f32 {
    let mut acc = 0f32;
    for b in 0..n {
        let (i, k) = (wb + b, ab + b);
        let qs = &w.qs[i * BLOCK / 2..(i + 1) * BLOCK / 2];
        let qa = &a.qs[k * BLOCK..(k + 1) * BLOCK];
        let mut isum = 0i32;
        for j in 0..BLOCK / 2 {
            isum += i32::from(qs[j] & 0x0F) * i32::from(qa[j]);
            isum += i32::from(qs[j] >> 4) * i32::from(qa[j + BLOCK / 2]);
        }
        acc += w.d[i].to_f32() * a.d[k] * isum as f32 + w.m[i].to_f32() * a.s[k];
    }
    acc
}

/// The same product for Q8_0 weights.
pub fn dot_q8_0(w: &QMatrix, wb: usize, a: &QActs, ab: usize, n: usize) -> f32 {
    let mut acc = 0f32;
    for b in 0..n {
        let (i, k) = (wb + b, ab + b);
        let qs = &w.qs[i * BLOCK..(i + 1) * BLOCK];
        let qa = &a.qs[k * BLOCK..(k + 1) * BLOCK];
        let isum: i32 = qs
            .iter()
            .zip(qa)
            .map(|(&x, &y)| i32::from(x as i8) * i32::from(y))
            .sum();
        acc += w.d[i].to_f32() * a.d[k] * isum as f32;
    }
    acc
}

/// Test values from a small LCG: varied signs and magnitudes in (-2, 2), the same on every
/// machine.
#[cfg(test)]
pub(crate) fn test_values(n: usize, seed: u32) -> Vec<f32> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            ((s >> 8) as f32 / (1u32 << 24) as f32 - 0.5) * 4.0
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::test_values as values;
    use super::*;

    #[test]
    fn q4_1_round_trip_is_within_half_a_step() {
        let x = values(4 * 64, 1);
        let w = QMatrix::quantize_q4_1(4, 64, &x).expect("quantize");
        let mut row = vec![0f32; 64];
        for r in 0..4 {
            w.dequantize_row(r, &mut row);
            for (b, (got, want)) in row
                .chunks(BLOCK)
                .zip(x[r * 64..(r + 1) * 64].chunks(BLOCK))
                .enumerate()
            {
                let step = w.d[r * 2 + b].to_f32();
                for (g, v) in got.iter().zip(want) {
                    assert!(
                        (g - v).abs() <= step * 0.5 + 1e-2,
                        "{g} vs {v}, step {step}"
                    );
                }
            }
        }
    }

    #[test]
    fn quantised_dot_is_close_to_the_float_dot() {
        let (rows, cols) = (3, 96);
        let x = values(rows * cols, 7);
        let w = QMatrix::quantize_q4_1(rows, cols, &x).expect("quantize");
        let v = values(cols, 9);
        let mut a = QActs::default();
        a.quantize(&v, 1, cols);
        let mut row = vec![0f32; cols];
        for r in 0..rows {
            w.dequantize_row(r, &mut row);
            let exact: f32 = row.iter().zip(&v).map(|(p, q)| p * q).sum();
            let got = dot_q4_1(&w, r * w.row_blocks(), &a, 0, w.row_blocks());
            assert!(
                (got - exact).abs() < 0.05 * (1.0 + exact.abs()),
                "{got} vs {exact}"
            );
        }
    }

    #[test]
    fn file_bytes_parse_and_sizes_are_checked() {
        // One Q8_0 block: scale 0.5 (f16 0x3800), values 0..32 as signed bytes.
        let mut bytes = vec![0x00, 0x38];
        bytes.extend((0..32u8).map(|q| q.wrapping_sub(16)));
        let w = QMatrix::from_file_bytes(Kind::Q8_0, 1, 32, &bytes).expect("parse");
        let mut row = vec![0f32; 32];
        w.dequantize_row(0, &mut row);
        assert_eq!(row[0], -8.0);
        assert_eq!(row[31], 7.5);
        let short = QMatrix::from_file_bytes(Kind::Q8_0, 1, 32, &bytes[1..]);
        assert!(matches!(short, Err(QuantError::Size { .. })));
        assert!(matches!(
            QMatrix::from_file_bytes(Kind::Q4_1, 1, 33, &[]),
            Err(QuantError::Ragged(33))
        ));
    }
}
