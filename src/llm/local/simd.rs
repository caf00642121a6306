//! AVX2 forms of the block dot products of `quant.rs` (x86-64, chosen at run time when the CPU
//! has AVX2 and FMA), and the dispatch that picks them or the portable ones.

use super::quant::{self, Kind, QActs, QMatrix, f16};

/// Whether the AVX2 kernels run on this CPU: AVX2, FMA and F16C (checked once).
pub fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::sync::OnceLock;
        static HAS: OnceLock<bool> = OnceLock::new();
        *HAS.get_or_init(|| {
            std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
                && std::arch::is_x86_feature_detected!("f16c")
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Row `r` of `w` times row `t` of `a`.
pub fn dot_row(w: &QMatrix, r: usize, a: &QActs, t: usize) -> f32 {
    let n = w.row_blocks();
    let (wb, ab) = (r * n, t * a.row_blocks());
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the CPU has AVX2, FMA and F16C (checked just above), all these functions need.
        return unsafe {
            match w.kind {
                Kind::Q4_1 => avx2::dot_q4_1(w, wb, a, ab, n),
                Kind::Q8_0 => avx2::dot_q8_0(w, wb, a, ab, n),
            }
        };
    }
    match w.kind {
        Kind::Q4_1 => quant::dot_q4_1(w, wb, a, ab, n),
        Kind::Q8_0 => quant::dot_q8_0(w, wb, a, ab, n),
    }
}

/// Row `r` of `w` times every row of `a`, into `out[..a.rows]`; the same values as
/// [`dot_row`] for each row. Q4_1 weights are widened once for four activation rows at a
/// time and multiplied with all four while in registers.
pub fn dot_rows(w: &QMatrix, r: usize, a: &QActs, out: &mut [f32]) {
    let n = w.row_blocks();
    let wb = r * n;
    #[cfg(target_arch = "x86_64")]
    if has_avx2() && w.kind == Kind::Q4_1 {
        let stride = a.row_blocks();
        let mut t = 0;
        while t + 4 <= a.rows {
            let starts = [t, t + 1, t + 2, t + 3].map(|t| t * stride);
            // SAFETY: the CPU has AVX2, FMA and F16C (checked just above), all it needs.
            let four = unsafe { avx2::dot_q4_1_x4(w, wb, a, starts, n) };
            out[t..t + 4].copy_from_slice(&four);
            t += 4;
        }
        for (t, y) in out.iter_mut().enumerate().take(a.rows).skip(t) {
            *y = dot_row(w, r, a, t);
        }
        return;
    }
    for (t, y) in out.iter_mut().enumerate().take(a.rows) {
        *y = dot_row(w, r, a, t);
    }
}

/// Attention of one query position over one span of positions, for a group of query heads
/// that share one key head: `qs` holds the group's queries (`hd` values each, one after
/// another), `keys` and `values` the span's `n` positions (`hd` values each, contiguous).
/// For each head, `out[h * (hd + 2)..]` receives the span's largest score, the sum of
/// `exp(score - largest)` and the values weighted by those terms (`hd`): a partial softmax
/// that spans combine. Scores are scaled by `scale`; `scores` is scratch.
pub fn attend_span(
    (qs, hd): (&[f32], usize),
    kv: (&[f16], &[f16]),
    scale: f32,
    scores: &mut Vec<f32>,
    out: &mut [f32],
) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2() && hd.is_multiple_of(8) {
        // SAFETY: the CPU has AVX2, FMA and F16C (checked just above); `hd` is a multiple
        // of 8, as the kernel requires.
        return unsafe { avx2::attend_span((qs, hd), kv, scale, scores, out) };
    }
    let (keys, values) = kv;
    let n = keys.len() / hd;
    scores.clear();
    for q in qs.chunks_exact(hd) {
        for k in keys.chunks_exact(hd) {
            let dot: f32 = q.iter().zip(k).map(|(a, b)| a * b.to_f32()).sum();
            scores.push(dot * scale);
        }
    }
    for (s, o) in scores.chunks_exact_mut(n).zip(out.chunks_exact_mut(hd + 2)) {
        let (max, sum) = exp_terms(s);
        o[0] = max;
        o[1] = sum;
        let acc = &mut o[2..];
        acc.fill(0.0);
        for (&w, v) in s.iter().zip(values.chunks_exact(hd)) {
            for (a, x) in acc.iter_mut().zip(v) {
                *a += w * x.to_f32();
            }
        }
    }
}

/// Replaces each score by `exp(score - max)`; returns the maximum and the sum of the terms.
fn exp_terms(s: &mut [f32]) -> (f32, f32) {
    let max = s.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0.0;
    for v in s.iter_mut() {
        *v = (*v - max).exp();
        sum += *v;
    }
    (max, sum)
}

/// In place, with the maximum subtracted first.
pub fn softmax(x: &mut [f32]) {
    let (_, sum) = exp_terms(x);
    let inv = 1.0 / sum;
    x.iter_mut().for_each(|v| *v *= inv);
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::super::quant::{BLOCK, QActs, QMatrix, f16};
    use std::arch::x86_64::*;

    /// Eight f16 scales from `x[at..at + 8]` as f32 lanes (panics when out of range).
    #[target_feature(enable = "avx2,fma,f16c")]
    fn halves(x: &[f16], at: usize) -> __m256 {
        let eight = &x[at..at + 8];
        // SAFETY: `eight` holds eight f16 values, 16 bytes, which is what the load reads.
        _mm256_cvtph_ps(unsafe { _mm_loadu_si128(eight.as_ptr().cast()) })
    }

    #[target_feature(enable = "avx2,fma,f16c")]
    fn hsum(v: __m256) -> f32 {
        let lo = _mm256_castps256_ps128(v);
        let hi = _mm256_extractf128_ps::<1>(v);
        let s = _mm_add_ps(lo, hi);
        let s = _mm_add_ps(s, _mm_movehl_ps(s, s));
        let s = _mm_add_ss(s, _mm_movehdup_ps(s));
        _mm_cvtss_f32(s)
    }

    /// The eight block sums of `p[0..8]` (each the sum of its eight lanes) as one vector.
    #[target_feature(enable = "avx2,fma,f16c")]
    fn block_sums(p: [__m256i; 8]) -> __m256i {
        let s01 = _mm256_hadd_epi32(p[0], p[1]);
        let s23 = _mm256_hadd_epi32(p[2], p[3]);
        let s45 = _mm256_hadd_epi32(p[4], p[5]);
        let s67 = _mm256_hadd_epi32(p[6], p[7]);
        let s0123 = _mm256_hadd_epi32(s01, s23);
        let s4567 = _mm256_hadd_epi32(s45, s67);
        let lo = _mm256_permute2x128_si256::<0x20>(s0123, s4567);
        let hi = _mm256_permute2x128_si256::<0x31>(s0123, s4567);
        _mm256_add_epi32(lo, hi)
    }

    /// 32 Q4_1 nibbles widened to bytes: low nibbles are elements 0..16, high ones 16..32.
    #[target_feature(enable = "avx2,fma,f16c")]
    fn nibbles(q: __m128i) -> __m256i {
        let both = _mm256_inserti128_si256::<1>(_mm256_castsi128_si256(q), _mm_srli_epi16::<4>(q));
        _mm256_and_si256(both, _mm256_set1_epi8(0x0F))
    }

    /// Eight lanes of `Σ_j q_w q_a` for one block (`maddubs`: unsigned × signed bytes).
    #[target_feature(enable = "avx2,fma,f16c")]
    fn products(w: __m256i, a: __m256i) -> __m256i {
        _mm256_madd_epi16(_mm256_maddubs_epi16(w, a), _mm256_set1_epi16(1))
    }

    /// Q4_1 weights · 8-bit activations over blocks `wb..wb+n` of `w` and `ab..ab+n` of `a`
    /// (out-of-range blocks panic), the nibbles widened as they are read.
    #[target_feature(enable = "avx2,fma,f16c")]
    pub fn dot_q4_1(w: &QMatrix, wb: usize, a: &QActs, ab: usize, n: usize) -> f32 {
        let wq = &w.qs[wb * BLOCK / 2..(wb + n) * BLOCK / 2];
        // SAFETY: `wq` holds `n` blocks of 16 bytes and `b < n`; loadu needs no alignment.
        let load = |b: usize| unsafe { _mm_loadu_si128(wq.as_ptr().add(b * BLOCK / 2).cast()) };
        q4_1_core(|b| nibbles(load(b)), w, wb, a, ab, n)
    }

    /// Row blocks `wb..wb+n` of `w` times four activation rows (their first blocks `abs`):
    /// each row goes through the operations of [`dot_q4_1`] in the same order, so each result
    /// is bit for bit that of [`dot_q4_1`]; the weights are widened once for the four. Plain
    /// loops, no closures: closures here were not inlined (a profile showed them as calls of
    /// their own in the hot loop).
    #[target_feature(enable = "avx2,fma,f16c")]
    pub fn dot_q4_1_x4(w: &QMatrix, wb: usize, a: &QActs, abs: [usize; 4], n: usize) -> [f32; 4] {
        let wq = &w.qs[wb * BLOCK / 2..(wb + n) * BLOCK / 2];
        let (wd, wm) = (&w.d[wb..wb + n], &w.m[wb..wb + n]);
        let mut aq: [&[i8]; 4] = [&[]; 4];
        let mut ad: [&[f32]; 4] = [&[]; 4];
        let mut as_: [&[f32]; 4] = [&[]; 4];
        for m in 0..4 {
            let ab = abs[m];
            aq[m] = &a.qs[ab * BLOCK..(ab + n) * BLOCK];
            ad[m] = &a.d[ab..ab + n];
            as_[m] = &a.s[ab..ab + n];
        }
        let mut acc = [_mm256_setzero_ps(); 4];
        let mut offsets = [_mm256_setzero_ps(); 4];
        let mut wv = [_mm256_setzero_si256(); 8];
        let mut p = [_mm256_setzero_si256(); 8];
        let groups = n / 8;
        for g in 0..groups {
            let b0 = g * 8;
            for (k, v) in wv.iter_mut().enumerate() {
                // SAFETY: `wq` holds `n` blocks of 16 bytes and `b0 + k < n`.
                *v = nibbles(unsafe { _mm_loadu_si128(wq.as_ptr().add((b0 + k) * 16).cast()) });
            }
            let (dw, mw) = (halves(wd, b0), halves(wm, b0));
            for m in 0..4 {
                for k in 0..8 {
                    // SAFETY: `aq[m]` holds `n` blocks of 32 bytes and `b0 + k < n`.
                    let av =
                        unsafe { _mm256_loadu_si256(aq[m].as_ptr().add((b0 + k) * BLOCK).cast()) };
                    p[k] = products(wv[k], av);
                }
                let sums = _mm256_cvtepi32_ps(block_sums(p));
                // SAFETY: `ad[m]` and `as_[m]` hold `n` floats and `b0 + 8 <= n`.
                let (da, sa) = unsafe {
                    (
                        _mm256_loadu_ps(ad[m].as_ptr().add(b0)),
                        _mm256_loadu_ps(as_[m].as_ptr().add(b0)),
                    )
                };
                acc[m] = _mm256_fmadd_ps(sums, _mm256_mul_ps(dw, da), acc[m]);
                offsets[m] = _mm256_fmadd_ps(mw, sa, offsets[m]);
            }
        }
        let mut out = [0f32; 4];
        for m in 0..4 {
            let mut rest = 0f32;
            for b in groups * 8..n {
                // SAFETY: block `b < n` of `wq` (16 bytes) and of `aq[m]` (32 bytes).
                let (wv, av) = unsafe {
                    (
                        nibbles(_mm_loadu_si128(wq.as_ptr().add(b * 16).cast())),
                        _mm256_loadu_si256(aq[m].as_ptr().add(b * BLOCK).cast()),
                    )
                };
                let sums = _mm256_cvtepi32_ps(products(wv, av));
                rest += hsum(sums) * wd[b].to_f32() * ad[m][b] + wm[b].to_f32() * as_[m][b];
            }
            out[m] = hsum(_mm256_add_ps(acc[m], offsets[m])) + rest;
        }
        out
    }

    /// The Q4_1 product given the widened weights of each block (`wv(b)`, `b < n`). Eight
    /// blocks at a time: their integer sums are gathered into one vector and scaled by eight
    /// `d_w d_a` at once; the offsets `m_w s_a` are one more product of vectors.
    #[target_feature(enable = "avx2,fma,f16c")]
    #[inline]
    fn q4_1_core<W: Fn(usize) -> __m256i>(
        wv: W,
        w: &QMatrix,
        wb: usize,
        a: &QActs,
        ab: usize,
        n: usize,
    ) -> f32 {
        let aq = &a.qs[ab * BLOCK..(ab + n) * BLOCK];
        let (wd, wm) = (&w.d[wb..wb + n], &w.m[wb..wb + n]);
        let (ad, as_) = (&a.d[ab..ab + n], &a.s[ab..ab + n]);
        // SAFETY (every load below): `aq` holds `n` blocks of 32 bytes and `ad`, `as_` `n`
        // floats (sliced above); each load reads block `b < n` or the eight floats from `b0`
        // with `b0 + 8 <= n`; loadu has no alignment requirement.
        let load_a = |b: usize| unsafe { _mm256_loadu_si256(aq.as_ptr().add(b * BLOCK).cast()) };
        let mut acc = _mm256_setzero_ps();
        let mut offsets = _mm256_setzero_ps();
        let groups = n / 8;
        for g in 0..groups {
            let b0 = g * 8;
            let p: [__m256i; 8] = std::array::from_fn(|k| products(wv(b0 + k), load_a(b0 + k)));
            let sums = _mm256_cvtepi32_ps(block_sums(p));
            let (da, sa) = unsafe {
                (
                    _mm256_loadu_ps(ad.as_ptr().add(b0)),
                    _mm256_loadu_ps(as_.as_ptr().add(b0)),
                )
            };
            acc = _mm256_fmadd_ps(sums, _mm256_mul_ps(halves(wd, b0), da), acc);
            offsets = _mm256_fmadd_ps(halves(wm, b0), sa, offsets);
        }
        let mut rest = 0f32;
        for b in groups * 8..n {
            let sums = _mm256_cvtepi32_ps(products(wv(b), load_a(b)));
            rest += hsum(sums) * wd[b].to_f32() * ad[b] + wm[b].to_f32() * as_[b];
        }
        hsum(_mm256_add_ps(acc, offsets)) + rest
    }

    /// Q8_0 weights: signed × signed through `maddubs` by moving the weights' signs onto the
    /// activations (|w| · sign(w)·a); grouped as in [`dot_q4_1`].
    #[target_feature(enable = "avx2,fma,f16c")]
    pub fn dot_q8_0(w: &QMatrix, wb: usize, a: &QActs, ab: usize, n: usize) -> f32 {
        let wq = &w.qs[wb * BLOCK..(wb + n) * BLOCK];
        let aq = &a.qs[ab * BLOCK..(ab + n) * BLOCK];
        let (wd, ad) = (&w.d[wb..wb + n], &a.d[ab..ab + n]);
        // SAFETY (every load below): both byte slices hold `n` blocks of 32 and `ad` `n`
        // floats (sliced above); loads read block `b < n` or floats `b0..b0 + 8` with
        // `b0 + 8 <= n`.
        let load =
            |q: &[i8], b: usize| unsafe { _mm256_loadu_si256(q.as_ptr().add(b * BLOCK).cast()) };
        let signed = |b: usize| {
            let (wv, av) = (load(wq_i8(wq), b), load(aq, b));
            products(_mm256_sign_epi8(wv, wv), _mm256_sign_epi8(av, wv))
        };
        let mut acc = _mm256_setzero_ps();
        let groups = n / 8;
        for g in 0..groups {
            let b0 = g * 8;
            let p: [__m256i; 8] = std::array::from_fn(|k| signed(b0 + k));
            let sums = _mm256_cvtepi32_ps(block_sums(p));
            let da = unsafe { _mm256_loadu_ps(ad.as_ptr().add(b0)) };
            acc = _mm256_fmadd_ps(sums, _mm256_mul_ps(halves(wd, b0), da), acc);
        }
        let mut rest = 0f32;
        for b in groups * 8..n {
            rest += hsum(_mm256_cvtepi32_ps(signed(b))) * wd[b].to_f32() * ad[b];
        }
        hsum(acc) + rest
    }

    /// Eight f16 values from `x[at..at + 8]` as f32 lanes (panics when out of range).
    #[target_feature(enable = "avx2,fma,f16c")]
    fn eight(x: &[f16], at: usize) -> __m256 {
        halves(x, at)
    }

    /// [`super::attend_span`] with the products eight lanes at a time, four positions at once
    /// (`hd` a multiple of 8).
    #[target_feature(enable = "avx2,fma,f16c")]
    pub fn attend_span(
        (qs, hd): (&[f32], usize),
        (keys, values): (&[f16], &[f16]),
        scale: f32,
        scores: &mut Vec<f32>,
        out: &mut [f32],
    ) {
        let n = keys.len() / hd;
        let heads = qs.len() / hd;
        scores.clear();
        scores.resize(heads * n, 0.0);
        // SAFETY (loads of `q`): `i + 8 <= hd`, the length of `q`.
        let lq = |q: &[f32], i: usize| unsafe { _mm256_loadu_ps(q.as_ptr().add(i)) };
        for (q, s) in qs.chunks_exact(hd).zip(scores.chunks_exact_mut(n)) {
            let quads = n / 4;
            for b in 0..quads {
                let p = b * 4;
                let mut acc = [_mm256_setzero_ps(); 4];
                for i in (0..hd).step_by(8) {
                    let qv = lq(q, i);
                    for (k, a) in acc.iter_mut().enumerate() {
                        *a = _mm256_fmadd_ps(qv, eight(keys, (p + k) * hd + i), *a);
                    }
                }
                for (k, a) in acc.iter().enumerate() {
                    s[p + k] = hsum(*a) * scale;
                }
            }
            for (p, sp) in s.iter_mut().enumerate().skip(quads * 4) {
                let mut a = _mm256_setzero_ps();
                for i in (0..hd).step_by(8) {
                    a = _mm256_fmadd_ps(lq(q, i), eight(keys, p * hd + i), a);
                }
                *sp = hsum(a) * scale;
            }
        }
        for (s, o) in scores.chunks_exact_mut(n).zip(out.chunks_exact_mut(hd + 2)) {
            let (max, sum) = exp_terms(s);
            o[0] = max;
            o[1] = sum;
            let acc = &mut o[2..];
            let mut i = 0;
            while i + 64 <= hd {
                weighted::<8>(s, values, hd, i, &mut acc[i..i + 64]);
                i += 64;
            }
            while i < hd {
                weighted::<1>(s, values, hd, i, &mut acc[i..i + 8]);
                i += 8;
            }
        }
    }

    /// [`super::exp_terms`] eight lanes at a time.
    #[target_feature(enable = "avx2,fma,f16c")]
    fn exp_terms(s: &mut [f32]) -> (f32, f32) {
        let max = s.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let m = _mm256_set1_ps(max);
        let mut sum = _mm256_setzero_ps();
        let mut chunks = s.chunks_exact_mut(8);
        for c in &mut chunks {
            // SAFETY: `c` holds eight floats, what the load and the store touch.
            unsafe {
                let e = exp(_mm256_sub_ps(_mm256_loadu_ps(c.as_ptr()), m));
                _mm256_storeu_ps(c.as_mut_ptr(), e);
                sum = _mm256_add_ps(sum, e);
            }
        }
        let mut rest = 0.0;
        for v in chunks.into_remainder() {
            *v = (*v - max).exp();
            rest += *v;
        }
        (max, hsum(sum) + rest)
    }

    /// `e^x` for `x <= 0` (below -87 it is 0): `2^n · p(r)` with `x = n ln 2 + r`,
    /// `|r| <= ln 2 / 2` and `p` a degree-6 polynomial (relative error about 2e-7).
    #[target_feature(enable = "avx2,fma,f16c")]
    fn exp(x: __m256) -> __m256 {
        let x = _mm256_max_ps(x, _mm256_set1_ps(-87.0));
        let n = _mm256_round_ps::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(
            _mm256_mul_ps(x, _mm256_set1_ps(std::f32::consts::LOG2_E)),
        );
        // ln 2 in two parts, so that n · ln 2 is subtracted exactly.
        let r = _mm256_fnmadd_ps(n, _mm256_set1_ps(0.693_359_4), x);
        let r = _mm256_fnmadd_ps(n, _mm256_set1_ps(-2.121_944_4e-4), r);
        let mut p = _mm256_set1_ps(1.0 / 720.0);
        for c in [1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0] {
            p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(c));
        }
        let bits = _mm256_slli_epi32::<23>(_mm256_add_epi32(
            _mm256_cvtps_epi32(n),
            _mm256_set1_epi32(127),
        ));
        _mm256_mul_ps(p, _mm256_castsi256_ps(bits))
    }

    /// `acc[..8 M] = Σ_p s[p] · values[p * hd + i..][..8 M]`, the `M` vectors kept in
    /// registers over all positions.
    #[target_feature(enable = "avx2,fma,f16c")]
    #[inline]
    fn weighted<const M: usize>(s: &[f32], values: &[f16], hd: usize, i: usize, acc: &mut [f32]) {
        let mut a = [_mm256_setzero_ps(); M];
        for (p, &w) in s.iter().enumerate() {
            let wv = _mm256_set1_ps(w);
            for (j, a) in a.iter_mut().enumerate() {
                *a = _mm256_fmadd_ps(wv, eight(values, p * hd + i + 8 * j), *a);
            }
        }
        for (j, a) in a.iter().enumerate() {
            let dst = &mut acc[8 * j..8 * j + 8];
            // SAFETY: `dst` holds eight floats, what the store writes.
            unsafe { _mm256_storeu_ps(dst.as_mut_ptr(), *a) };
        }
    }

    /// The weight bytes seen as signed (Q8_0 stores signed bytes).
    fn wq_i8(q: &[u8]) -> &[i8] {
        // SAFETY: u8 and i8 have the same size and alignment, and every bit pattern is valid
        // for both.
        unsafe { std::slice::from_raw_parts(q.as_ptr().cast(), q.len()) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::llm::local::quant::{BLOCK, f16, test_values as values};

    /// Extreme bytes too: -128 activations never occur (quantisation stops at ±127), but
    /// -128 weights can come from a file.
    fn q8_matrix(rows: usize, cols: usize) -> QMatrix {
        let blocks = rows * cols / BLOCK;
        QMatrix {
            kind: Kind::Q8_0,
            rows,
            cols,
            d: (0..blocks)
                .map(|i| f16::from_f32(0.01 + i as f32 * 1e-3))
                .collect(),
            m: Vec::new(),
            qs: (0..rows * cols).map(|i| (i * 37 % 256) as u8).collect(),
        }
    }

    #[test]
    fn attention_span_agrees_with_plain_loops() {
        // A group of three query heads over seven positions (one quad and a tail of three),
        // for head sizes of 64 (registers) and 72 (a remainder of eight lanes).
        for hd in [64, 72] {
            let n = 7;
            let to16 = |v: Vec<f32>| v.into_iter().map(f16::from_f32).collect::<Vec<_>>();
            let keys = to16(values(n * hd, 21));
            let vals = to16(values(n * hd, 23));
            let qs = values(3 * hd, 25);
            let mut scores = Vec::new();
            let mut got = vec![0f32; 3 * (hd + 2)];
            attend_span((&qs, hd), (&keys, &vals), 0.3, &mut scores, &mut got);
            for (h, q) in qs.chunks(hd).enumerate() {
                let s: Vec<f32> = keys
                    .chunks(hd)
                    .map(|k| q.iter().zip(k).map(|(a, b)| a * b.to_f32()).sum::<f32>() * 0.3)
                    .collect();
                let max = s.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                let w: Vec<f32> = s.iter().map(|v| (v - max).exp()).collect();
                let o = &got[h * (hd + 2)..][..hd + 2];
                assert!(
                    (o[0] - max).abs() < 1e-4,
                    "hd {hd} head {h}: {} vs {max}",
                    o[0]
                );
                assert!((o[1] - w.iter().sum::<f32>()).abs() < 1e-4);
                for i in 0..hd {
                    let want: f32 = (0..n).map(|p| w[p] * vals[p * hd + i].to_f32()).sum();
                    assert!(
                        (o[2 + i] - want).abs() < 1e-4,
                        "hd {hd}, head {h}, value {i}: {} vs {want}",
                        o[2 + i]
                    );
                }
            }
        }
    }

    #[test]
    fn dispatch_agrees_with_the_portable_products() {
        // 640 columns: two groups of eight blocks and a rest of four; six activation rows: one
        // group of four and two alone.
        let (rows, cols, acts) = (5, 640, 6);
        let w4 = QMatrix::quantize_q4_1(rows, cols, &values(rows * cols, 3)).expect("q4");
        let w8 = q8_matrix(rows, cols);
        let mut a = QActs::default();
        a.quantize(&values(acts * cols, 5), acts, cols);
        let n = cols / BLOCK;
        for r in 0..rows {
            let mut many = [0f32; 6];
            assert_eq!(many.len(), acts);
            dot_rows(&w4, r, &a, &mut many);
            for (t, many) in many.iter().enumerate() {
                let fast4 = dot_row(&w4, r, &a, t);
                let slow4 = quant::dot_q4_1(&w4, r * n, &a, t * n, n);
                assert!(
                    (fast4 - slow4).abs() <= 1e-4 * (1.0 + slow4.abs()),
                    "{fast4} {slow4}"
                );
                assert_eq!(many.to_bits(), fast4.to_bits(), "one row at a time or many");
                let fast8 = dot_row(&w8, r, &a, t);
                let slow8 = quant::dot_q8_0(&w8, r * n, &a, t * n, n);
                assert!(
                    (fast8 - slow8).abs() <= 1e-4 * (1.0 + slow8.abs()),
                    "{fast8} {slow8}"
                );
            }
        }
    }
}
