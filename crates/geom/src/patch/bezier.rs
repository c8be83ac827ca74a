//! Tensor-product (rational) Bezier patches of any degree: the common form every bicubic basis
//! and every NURBS span is converted to (RISpec 3.2 section 5.2 "Patches"; paper section 5.2).
//!
//! Evaluation is by Bernstein polynomials in homogeneous space with the quotient rule for the
//! derivatives of rational patches. Bounds of a sub-range come from the convex hull of the
//! sub-patch's Bezier control points, extracted by blossoming (exact de Casteljau subdivision
//! in f64), so they are conservative for positive weights. Splitting never rebuilds control
//! points: a sub-patch re-evaluates its parent's parameterisation over its sub-range, so the
//! two halves of a split evaluate their shared edge with the same arithmetic (section 6.6).

use tessera_math::{Bound3, Vec3, Vec4};

use super::primvar::MAX_DEGREE;

/// Bernstein basis values `b[i] = B_{i,n}(t)` and derivatives `d[i] = B'_{i,n}(t)`.
pub(crate) fn bernstein(n: usize, t: f32, b: &mut [f32], d: &mut [f32]) {
    // Build the basis of degree n by the de Casteljau recurrence; keep degree n-1 for the
    // derivative. Exact at t = 0 and t = 1 (one weight is 1, the others 0).
    let s = 1.0 - t;
    b[0] = 1.0;
    for k in 1..=n {
        if k == n {
            // b currently holds degree n-1: derivative B'_{i,n} = n (B_{i-1,n-1} - B_{i,n-1}).
            for i in 0..=n {
                let lo = if i > 0 { b[i - 1] } else { 0.0 };
                let hi = if i < n { b[i] } else { 0.0 };
                d[i] = n as f32 * (lo - hi);
            }
        }
        let mut prev = 0.0;
        for bi in b.iter_mut().take(k) {
            let cur = *bi;
            *bi = s * cur + prev;
            prev = t * cur;
        }
        b[k] = prev;
    }
    if n == 0 {
        d[0] = 0.0;
    }
}

/// The basis values of [`bernstein`] without the derivatives (the same arithmetic).
fn bernstein_only(n: usize, t: f32, b: &mut [f32]) {
    let s = 1.0 - t;
    b[0] = 1.0;
    for k in 1..=n {
        let mut prev = 0.0;
        for bi in b.iter_mut().take(k) {
            let cur = *bi;
            *bi = s * cur + prev;
            prev = t * cur;
        }
        b[k] = prev;
    }
}

/// A tensor-product rational Bezier patch in homogeneous coordinates.
#[derive(Clone, Debug)]
pub(crate) struct Bezier {
    /// Degree in u.
    pub du: usize,
    /// Degree in v.
    pub dv: usize,
    /// Control points, `(du+1) x (dv+1)`, point (i, j) at `j*(du+1)+i`.
    pub cp: Vec<Vec4>,
    /// False when every weight is exactly 1 (the division is skipped).
    pub rational: bool,
}

impl Bezier {
    /// A patch from homogeneous control points.
    pub(crate) fn new(du: usize, dv: usize, cp: Vec<Vec4>) -> Bezier {
        let rational = cp.iter().any(|p| p.w != 1.0);
        Bezier {
            du,
            dv,
            cp,
            rational,
        }
    }

    /// Position and derivatives at (u, v).
    pub(crate) fn eval(&self, u: f32, v: f32) -> (Vec3, Vec3, Vec3) {
        let (du, dv) = (self.du, self.dv);
        let mut bu = [0.0f32; MAX_DEGREE + 1];
        let mut dbu = [0.0f32; MAX_DEGREE + 1];
        let mut bv = [0.0f32; MAX_DEGREE + 1];
        let mut dbv = [0.0f32; MAX_DEGREE + 1];
        bernstein(du, u, &mut bu, &mut dbu);
        bernstein(dv, v, &mut bv, &mut dbv);
        let (mut h, mut hu, mut hv) = (Vec4::ZERO, Vec4::ZERO, Vec4::ZERO);
        for i in 0..=du {
            // Inner sum along v first, in the same order for every (u, v): a shared edge of two
            // sub-patches of this patch evaluates to the same bits from either side.
            let (mut s, mut sv) = (Vec4::ZERO, Vec4::ZERO);
            for j in 0..=dv {
                let p = self.cp[j * (du + 1) + i];
                s += p * bv[j];
                sv += p * dbv[j];
            }
            h += s * bu[i];
            hu += s * dbu[i];
            hv += sv * bu[i];
        }
        self.finish(h, hu, hv)
    }

    /// The position alone: the same arithmetic as [`Bezier::eval`]'s position (bit-identical),
    /// without the derivatives.
    pub(crate) fn eval_pos(&self, u: f32, v: f32) -> Vec3 {
        let (du, dv) = (self.du, self.dv);
        let mut bu = [0.0f32; MAX_DEGREE + 1];
        let mut bv = [0.0f32; MAX_DEGREE + 1];
        bernstein_only(du, u, &mut bu);
        bernstein_only(dv, v, &mut bv);
        let mut h = Vec4::ZERO;
        for (i, &bi) in bu.iter().enumerate().take(du + 1) {
            let mut s = Vec4::ZERO;
            for (j, &bj) in bv.iter().enumerate().take(dv + 1) {
                s += self.cp[j * (du + 1) + i] * bj;
            }
            h += s * bi;
        }
        if !self.rational {
            return h.truncate();
        }
        let w = if h.w != 0.0 { h.w } else { f32::MIN_POSITIVE };
        h.truncate() / w
    }

    /// Evaluate at every `(us[i], vs[j])` (row-major, u fastest) with the same arithmetic as
    /// [`Bezier::eval`] (bit-identical results), sharing the Bernstein weights of each column
    /// and the v-sums of each row.
    pub(crate) fn eval_grid(&self, us: &[f32], vs: &[f32], out: &mut Vec<(Vec3, Vec3, Vec3)>) {
        let (du, dv) = (self.du, self.dv);
        let cols: Vec<([f32; MAX_DEGREE + 1], [f32; MAX_DEGREE + 1])> = us
            .iter()
            .map(|&u| {
                let mut b = [0.0f32; MAX_DEGREE + 1];
                let mut d = [0.0f32; MAX_DEGREE + 1];
                bernstein(du, u, &mut b, &mut d);
                (b, d)
            })
            .collect();
        let mut s = [Vec4::ZERO; MAX_DEGREE + 1];
        let mut sv = [Vec4::ZERO; MAX_DEGREE + 1];
        for &v in vs {
            let mut bv = [0.0f32; MAX_DEGREE + 1];
            let mut dbv = [0.0f32; MAX_DEGREE + 1];
            bernstein(dv, v, &mut bv, &mut dbv);
            for i in 0..=du {
                let (mut a, mut b) = (Vec4::ZERO, Vec4::ZERO);
                for j in 0..=dv {
                    let p = self.cp[j * (du + 1) + i];
                    a += p * bv[j];
                    b += p * dbv[j];
                }
                s[i] = a;
                sv[i] = b;
            }
            for (bu, dbu) in &cols {
                let (mut h, mut hu, mut hv) = (Vec4::ZERO, Vec4::ZERO, Vec4::ZERO);
                for i in 0..=du {
                    h += s[i] * bu[i];
                    hu += s[i] * dbu[i];
                    hv += sv[i] * bu[i];
                }
                out.push(self.finish(h, hu, hv));
            }
        }
    }

    fn finish(&self, h: Vec4, hu: Vec4, hv: Vec4) -> (Vec3, Vec3, Vec3) {
        if !self.rational {
            return (h.truncate(), hu.truncate(), hv.truncate());
        }
        let w = if h.w != 0.0 { h.w } else { f32::MIN_POSITIVE };
        let p = h.truncate() / w;
        let pu = (hu.truncate() - p * hu.w) / w;
        let pv = (hv.truncate() - p * hv.w) / w;
        (p, pu, pv)
    }

    /// The Bezier control points of the sub-patch over `[u0,u1] x [v0,v1]` (homogeneous, f64).
    pub(crate) fn sub_patch(&self, range: [f32; 4]) -> Vec<[f64; 4]> {
        let (du, dv) = (self.du, self.dv);
        let [u0, u1, v0, v1] = range.map(|x| x as f64);
        let mut pts: Vec<[f64; 4]> = self
            .cp
            .iter()
            .map(|p| [p.x as f64, p.y as f64, p.z as f64, p.w as f64])
            .collect();
        let mut line = [[0.0f64; 4]; MAX_DEGREE + 1];
        let mut tmp = [[0.0f64; 4]; MAX_DEGREE + 1];
        // Rows (along u) for each j, then columns (along v) for each i.
        for j in 0..=dv {
            for i in 0..=du {
                line[i] = pts[j * (du + 1) + i];
            }
            for (k, out) in tmp.iter_mut().enumerate().take(du + 1) {
                *out = blossom(&line, du, k, u0, u1);
            }
            for i in 0..=du {
                pts[j * (du + 1) + i] = tmp[i];
            }
        }
        for i in 0..=du {
            for j in 0..=dv {
                line[j] = pts[j * (du + 1) + i];
            }
            for (k, out) in tmp.iter_mut().enumerate().take(dv + 1) {
                *out = blossom(&line, dv, k, v0, v1);
            }
            for j in 0..=dv {
                pts[j * (du + 1) + i] = tmp[j];
            }
        }
        pts
    }

    /// A conservative bound over the sub-range.
    pub(crate) fn bound(&self, range: [f32; 4]) -> Bound3 {
        let pts = self.sub_patch(range);
        if pts.iter().all(|p| p[3] > 0.0) {
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            for p in &pts {
                for k in 0..3 {
                    let x = p[k] / p[3];
                    lo[k] = lo[k].min(x);
                    hi[k] = hi[k].max(x);
                }
            }
            let b = Bound3::new(
                Vec3::new(lo[0] as f32, lo[1] as f32, lo[2] as f32),
                Vec3::new(hi[0] as f32, hi[1] as f32, hi[2] as f32),
            );
            // f32 evaluation sums (du+1)(dv+1) products of control points that can be much
            // larger than the patch (power basis, cancellation): pad by their magnitude.
            let wmin = self.cp.iter().map(|p| p.w).fold(f32::INFINITY, f32::min);
            let mag = self
                .cp
                .iter()
                .map(|p| p.truncate().abs().max_element())
                .fold(0.0f32, f32::max)
                / if self.rational { wmin.max(1e-30) } else { 1.0 };
            let terms = ((self.du + 1) * (self.dv + 1)) as f32;
            pad(b).dilate(mag * terms * 1e-6)
        } else {
            // Non-positive weights: the convex hull property fails (the surface may pass
            // through infinity). Bound a dense sample, padded by a quarter of its size; this is
            // not guaranteed and such patches are unusual in practice.
            let [u0, u1, v0, v1] = range;
            let mut b = Bound3::EMPTY;
            for j in 0..=16 {
                for i in 0..=16 {
                    let u = u0 + (u1 - u0) * (i as f32 / 16.0);
                    let v = v0 + (v1 - v0) * (j as f32 / 16.0);
                    let p = self.eval(u, v).0;
                    if p.is_finite() {
                        b.extend(p);
                    }
                }
            }
            let mag = b.min.abs().max(b.max.abs()).max_element();
            b.dilate(0.25 * b.diagonal().max_element() + 1e-5 * mag)
        }
    }
}

/// Grow a bound by a small multiple of its magnitude so that f32 evaluation rounding of points
/// inside the exact bound can never land outside it.
pub(crate) fn pad(b: Bound3) -> Bound3 {
    if b.is_empty() {
        return b;
    }
    let mag = b.min.abs().max(b.max.abs()).max_element();
    b.dilate(mag * 4e-6 + 1e-30)
}

/// Control point `k` of the segment `[a, b]` of a degree-n Bezier curve: the blossom
/// `f(a, ..., a, b, ..., b)` with `n - k` a's and `k` b's.
fn blossom(pts: &[[f64; 4]; MAX_DEGREE + 1], n: usize, k: usize, a: f64, b: f64) -> [f64; 4] {
    let mut q = *pts;
    for level in 0..n {
        let t = if level < n - k { a } else { b };
        for i in 0..n - level {
            let next = q[i + 1];
            for (c, x) in q[i].iter_mut().enumerate() {
                *x = *x * (1.0 - t) + next[c] * t;
            }
        }
    }
    q[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binom(n: usize, k: usize) -> f32 {
        (0..k).fold(1.0, |acc, i| acc * (n - i) as f32 / (i + 1) as f32)
    }

    /// The position-only evaluation gives exactly `eval`'s position, rational or not.
    #[test]
    fn eval_pos_is_bit_identical_to_eval() {
        for rational in [false, true] {
            let cp: Vec<Vec4> = (0..16)
                .map(|k| {
                    let w = if rational {
                        0.5 + (k % 3) as f32 * 0.4
                    } else {
                        1.0
                    };
                    Vec4::new(
                        k as f32 * 0.37,
                        (k * 7 % 5) as f32,
                        (k * k % 11) as f32 * 0.1,
                        1.0,
                    ) * w
                })
                .collect();
            let b = Bezier {
                du: 3,
                dv: 3,
                cp,
                rational,
            };
            for a in 0..=20 {
                for c in 0..=20 {
                    let (u, v) = (a as f32 / 20.0 * 0.93 + 0.011, c as f32 / 20.0);
                    assert_eq!(b.eval_pos(u, v), b.eval(u, v).0);
                }
            }
        }
    }

    #[test]
    fn bernstein_matches_closed_form_and_sums_to_one() {
        for n in 0..=6 {
            for &t in &[0.0f32, 0.1, 0.37, 0.5, 0.9, 1.0] {
                let mut b = [0.0; 16];
                let mut d = [0.0; 16];
                bernstein(n, t, &mut b, &mut d);
                let mut sum = 0.0;
                for i in 0..=n {
                    let want = binom(n, i) * t.powi(i as i32) * (1.0 - t).powi((n - i) as i32);
                    assert!((b[i] - want).abs() < 1e-6, "n {n} i {i} t {t}");
                    sum += b[i];
                    // Derivative by central difference (tolerance 1e-2 for f32 differences).
                    if t > 0.01 && t < 0.99 {
                        let h = 1e-3f32;
                        let f = |x: f32| {
                            binom(n, i) * x.powi(i as i32) * (1.0 - x).powi((n - i) as i32)
                        };
                        let fd = (f(t + h) - f(t - h)) / (2.0 * h);
                        assert!((d[i] - fd).abs() < 1e-2, "deriv n {n} i {i} t {t}");
                    }
                }
                assert!((sum - 1.0).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn sub_patch_reproduces_the_surface() {
        let cp: Vec<Vec4> = (0..16)
            .map(|k| {
                let (i, j) = (k % 4, k / 4);
                Vec4::new(
                    i as f32,
                    j as f32,
                    ((i * 7 + j * 3) % 5) as f32,
                    1.0 + 0.1 * k as f32,
                )
            })
            .collect();
        let b = Bezier::new(3, 3, cp);
        let range = [0.2, 0.7, 0.1, 0.4];
        let sub = b.sub_patch(range);
        let sub = Bezier::new(
            3,
            3,
            sub.iter()
                .map(|p| Vec4::new(p[0] as f32, p[1] as f32, p[2] as f32, p[3] as f32))
                .collect(),
        );
        for &(s, t) in &[(0.0f32, 0.0f32), (0.5, 0.5), (1.0, 0.3), (0.25, 1.0)] {
            let a = sub.eval(s, t).0;
            let c = b.eval(0.2 + 0.5 * s, 0.1 + 0.3 * t).0;
            assert!((a - c).length() < 1e-5, "{a} vs {c}");
        }
    }
}
