//! Bilinear and bicubic patch meshes (RISpec 3.2 section 5.2, `Patch` and `PatchMesh`).
//!
//! A bicubic mesh of `nu x nv` control points with basis steps `ustep`, `vstep` has
//! `(nu-4)/ustep + 1` patches along u when nonperiodic and `nu/ustep` when periodic (the
//! control points wrap); bilinear meshes have `nu-1` or `nu`. Each sub-patch's 4x4 geometry
//! matrix `G` is converted to Bezier form, `G_bez = (Bez^-1 B_u) G (Bez^-1 B_v)^T`, in object
//! space (so Hermite tangents and power-basis coefficients are transformed correctly) and the
//! Bezier control points are then transformed as homogeneous points. With "P" (all w = 1) the
//! basis applies to x, y, z only; with "Pw" to the homogeneous coordinates (RISpec's matrix
//! form applied to (x, y, z, w)).
//!
//! Primitive variables: uniform per patch (index `j*nupatches+i`); varying at the patch
//! corners of the mesh, `(nupatches+1) x (nvpatches+1)` values nonperiodic and `nupatches`
//! along a periodic direction (wrapping); vertex through the same basis change as P;
//! facevarying like varying (the count the scene checks, as PRMan). The primitive's u, v run
//! from 0 to 1 over the whole mesh, so TextureCoordinates apply to the whole mesh's corners.

use tessera_math::{Vec2, Vec4};

use super::bezier::Bezier;
use super::primvar::{gather, FaceIdx, FaceVars, Interp, StDefault, Xf};
use super::{GeomError, Piece, PrimDefaults, Surface};
use crate::prim::{CubicBasis, PrimVars, Wrap};

/// Inverse of the Bezier basis matrix.
const BEZ_INV: [[f64; 4]; 4] = [
    [0.0, 0.0, 0.0, 1.0],
    [0.0, 0.0, 1.0 / 3.0, 1.0],
    [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0],
    [1.0, 1.0, 1.0, 1.0],
];

/// The matrix taking a basis's geometry vector to Bezier control points.
pub(crate) fn to_bezier(b: &CubicBasis) -> [[f64; 4]; 4] {
    let mut m = [[0.0f64; 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = (0..4).map(|k| BEZ_INV[i][k] * b.matrix[k][j] as f64).sum();
        }
    }
    m
}

/// Apply `mu` along u and `mv` along v to a 4x4 geometry of `d`-float values
/// (`g[(l*4+k)*d + c]` is component c of the point with u index k and v index l).
pub(crate) fn convert(g: &[f64], d: usize, mu: &[[f64; 4]; 4], mv: &[[f64; 4]; 4]) -> Vec<f64> {
    let mut q = vec![0.0f64; 16 * d];
    for l in 0..4 {
        for i in 0..4 {
            for c in 0..d {
                q[(l * 4 + i) * d + c] = (0..4).map(|k| mu[i][k] * g[(l * 4 + k) * d + c]).sum();
            }
        }
    }
    let mut r = vec![0.0f64; 16 * d];
    for j in 0..4 {
        for i in 0..4 {
            for c in 0..d {
                r[(j * 4 + i) * d + c] = (0..4).map(|l| mv[j][l] * q[(l * 4 + i) * d + c]).sum();
            }
        }
    }
    r
}

/// Number of patches along a direction and the control index of patch `p`'s `k`-th point.
struct Dir {
    n: usize,
    step: usize,
    periodic: bool,
    npatches: usize,
}

impl Dir {
    fn new(n: usize, order: usize, step: usize, wrap: Wrap) -> Result<Dir, GeomError> {
        let step = step.max(1);
        let periodic = wrap == Wrap::Periodic;
        let npatches = if periodic {
            n / step
        } else if n >= order {
            (n - order) / step + 1
        } else {
            0
        };
        if npatches == 0 {
            return Err(GeomError::Bad(format!(
                "patch mesh has {n} control points in a direction, too few for its basis"
            )));
        }
        Ok(Dir {
            n,
            step,
            periodic,
            npatches,
        })
    }
    fn cv(&self, p: usize, k: usize) -> usize {
        let i = p * self.step + k;
        if self.periodic {
            i % self.n
        } else {
            i
        }
    }
    /// Varying values along this direction and the varying index of patch corner `c`.
    fn nvarying(&self) -> usize {
        if self.periodic {
            self.npatches
        } else {
            self.npatches + 1
        }
    }
    fn vary(&self, c: usize) -> usize {
        c % self.nvarying()
    }
}

fn tex_corners(d: &PrimDefaults) -> [Vec2; 4] {
    let s = d.st;
    [
        Vec2::new(s[0], s[1]),
        Vec2::new(s[2], s[3]),
        Vec2::new(s[4], s[5]),
        Vec2::new(s[6], s[7]),
    ]
}

/// The piece of patch `(pi, pj)` of a patch mesh with directions `du`, `dv`: its uniform
/// face, varying (and facevarying) corners and texture defaults, and its vertex-class values
/// through `vertex`.
fn mesh_piece(
    surface: Surface,
    (du, dv, pi, pj): (&Dir, &Dir, usize, usize),
    vertex: &dyn Fn(&str, &[f32], usize) -> Result<Interp, GeomError>,
    vars: &PrimVars,
    defaults: &PrimDefaults,
    xf: &Xf,
) -> Result<Piece, GeomError> {
    let face = pj * du.npatches + pi;
    let nvu = du.nvarying();
    let varying = [
        dv.vary(pj) * nvu + du.vary(pi),
        dv.vary(pj) * nvu + du.vary(pi + 1),
        dv.vary(pj + 1) * nvu + du.vary(pi),
        dv.vary(pj + 1) * nvu + du.vary(pi + 1),
    ];
    let fi = FaceIdx {
        uniform: face,
        varying,
        facevarying: varying,
        vertex,
        sub: [0.0, 1.0, 0.0, 1.0],
    };
    let uvd = Vec2::new(1.0 / du.npatches as f32, 1.0 / dv.npatches as f32);
    let uv0 = Vec2::new(pi as f32 * uvd.x, pj as f32 * uvd.y);
    let fv = FaceVars::build(
        vars,
        &fi,
        defaults,
        xf,
        (uv0, uvd),
        StDefault::TexCoords(tex_corners(defaults)),
    )?;
    Ok(Piece {
        surface,
        vars: fv,
        face_id: face as u32,
    })
}

/// Patches of a bilinear mesh.
#[allow(clippy::too_many_arguments)]
pub(crate) fn bilinear_mesh(
    nu: usize,
    nv: usize,
    uwrap: Wrap,
    vwrap: Wrap,
    p: &[[f32; 4]],
    vars: &PrimVars,
    defaults: &PrimDefaults,
    xf: &Xf,
) -> Result<Vec<Piece>, GeomError> {
    let du = Dir::new(nu, 2, 1, uwrap)?;
    let dv = Dir::new(nv, 2, 1, vwrap)?;
    if p.len() < nu * nv {
        return Err(GeomError::Bad(format!(
            "bilinear mesh needs {} vertices, got {}",
            nu * nv,
            p.len()
        )));
    }
    let mut out = Vec::with_capacity(du.npatches * dv.npatches);
    for pj in 0..dv.npatches {
        for pi in 0..du.npatches {
            let idx = [
                dv.cv(pj, 0) * nu + du.cv(pi, 0),
                dv.cv(pj, 0) * nu + du.cv(pi, 1),
                dv.cv(pj, 1) * nu + du.cv(pi, 0),
                dv.cv(pj, 1) * nu + du.cv(pi, 1),
            ];
            let corners = idx.map(|k| {
                let q = p[k];
                let h = xf.m * Vec4::new(q[0], q[1], q[2], q[3]);
                let w = if h.w != 0.0 { h.w } else { 1.0 };
                h.truncate() / w
            });
            let vertex = |_name: &str, vals: &[f32], size: usize| -> Result<Interp, GeomError> {
                Ok(Interp::Bilinear(gather("vertex", vals, size, &idx)?))
            };
            let piece = mesh_piece(
                Surface::Bilinear { p: corners },
                (&du, &dv, pi, pj),
                &vertex,
                vars,
                defaults,
                xf,
            )?;
            out.push(piece);
        }
    }
    Ok(out)
}

/// Patches of a bicubic mesh, each converted to Bezier form.
#[allow(clippy::too_many_arguments)]
pub(crate) fn bicubic_mesh(
    nu: usize,
    nv: usize,
    uwrap: Wrap,
    vwrap: Wrap,
    ubasis: &CubicBasis,
    vbasis: &CubicBasis,
    p: &[[f32; 4]],
    vars: &PrimVars,
    defaults: &PrimDefaults,
    xf: &Xf,
) -> Result<Vec<Piece>, GeomError> {
    let du = Dir::new(nu, 4, ubasis.step, uwrap)?;
    let dv = Dir::new(nv, 4, vbasis.step, vwrap)?;
    if p.len() < nu * nv {
        return Err(GeomError::Bad(format!(
            "bicubic mesh needs {} vertices, got {}",
            nu * nv,
            p.len()
        )));
    }
    let mu = to_bezier(ubasis);
    let mv = to_bezier(vbasis);
    // "P" (every w = 1) is polynomial: the basis applies to x, y, z and w stays 1 (bases such
    // as Hermite and power do not sum to one, so converting w would wrongly make the patch
    // rational). "Pw" converts in homogeneous space.
    let rational = p[..nu * nv].iter().any(|q| q[3] != 1.0);
    let mut out = Vec::with_capacity(du.npatches * dv.npatches);
    for pj in 0..dv.npatches {
        for pi in 0..du.npatches {
            // Control indices, u index k, v index l at l*4+k.
            let mut idx = [0usize; 16];
            for l in 0..4 {
                for k in 0..4 {
                    idx[l * 4 + k] = dv.cv(pj, l) * nu + du.cv(pi, k);
                }
            }
            let mut g = vec![0.0f64; 64];
            for (n, &k) in idx.iter().enumerate() {
                for c in 0..4 {
                    g[n * 4 + c] = p[k][c] as f64;
                }
            }
            let bez = convert(&g, 4, &mu, &mv);
            let cp: Vec<Vec4> = (0..16)
                .map(|n| {
                    let h = Vec4::new(
                        bez[n * 4] as f32,
                        bez[n * 4 + 1] as f32,
                        bez[n * 4 + 2] as f32,
                        if rational { bez[n * 4 + 3] as f32 } else { 1.0 },
                    );
                    xf.m * h
                })
                .collect();
            let vertex = |_name: &str, vals: &[f32], size: usize| -> Result<Interp, GeomError> {
                let gv: Vec<f64> = gather("vertex", vals, size, &idx)?
                    .iter()
                    .map(|&x| x as f64)
                    .collect();
                let b = convert(&gv, size, &mu, &mv);
                Ok(Interp::Bezier {
                    du: 3,
                    dv: 3,
                    cp: b.iter().map(|&x| x as f32).collect(),
                })
            };
            let piece = mesh_piece(
                Surface::Bezier(Bezier::new(3, 3, cp)),
                (&du, &dv, pi, pj),
                &vertex,
                vars,
                defaults,
                xf,
            )?;
            out.push(piece);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bezier_basis_converts_to_identity() {
        let m = to_bezier(&CubicBasis::BEZIER);
        for (i, row) in m.iter().enumerate() {
            for (j, &x) in row.iter().enumerate() {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((x - want).abs() < 1e-12, "{i} {j} {x}");
            }
        }
    }

    #[test]
    fn bspline_conversion_is_the_known_matrix() {
        // Uniform cubic B-spline to Bezier: rows (1 4 1)/6, (4 2)/6, (2 4)/6, (1 4 1)/6.
        let m = to_bezier(&CubicBasis::BSPLINE);
        let want = [
            [1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0, 0.0],
            [0.0, 4.0 / 6.0, 2.0 / 6.0, 0.0],
            [0.0, 2.0 / 6.0, 4.0 / 6.0, 0.0],
            [0.0, 1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0],
        ];
        for i in 0..4 {
            for j in 0..4 {
                assert!((m[i][j] - want[i][j]).abs() < 1e-7, "{i} {j}");
            }
        }
    }
}
