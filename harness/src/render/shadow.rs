//! The main light's shadow map frustum: an orthographic view along the light, fitted every frame to
//! the bounding boxes of what casts shadows, so the map's texels cover only where a shadow can
//! start (a receiver outside that square cannot be shadowed, and samples as lit).
//!
//! The fit is a pure function of the bodies' poses, so a frame never depends on the frames before
//! it. Its side is rounded up to [`SIDE_STEP`] and its centre snapped to whole texels, so the
//! shadows of bodies that do not move stay on the same texels while the fit's side is unchanged.

use nalgebra::{Isometry3, Matrix4, Point3, Vector3};

use super::mesh::Vertex;

/// How far the light's eye sits behind the scene's centre, and the depth range it sees (metres).
const DEPTH: f64 = 6.0;
/// The fit's side is a multiple of this (metres).
pub const SIDE_STEP: f64 = 0.125;
/// Room around the casters, so the comparison filter's 2x2 footprint at a caster's edge stays on
/// the map (metres).
const MARGIN: f64 = 0.02;

/// Where the light looks from, and each body slot's shadow-casting geometry as a box in its frame.
#[derive(Debug, Clone)]
pub struct ShadowFrustum {
    light_view: Isometry3<f64>,
    /// (slot, corners of the slot's caster vertices' bounding box in the body frame).
    casters: Vec<(usize, [Point3<f64>; 8])>,
    map_size: u32,
}

impl ShadowFrustum {
    /// `centre` is where the light's view is aimed (fixed for an episode); `casters` are the
    /// vertices drawn into the shadow map, in their slot's frame.
    pub fn new(
        centre: Point3<f64>,
        direction: Vector3<f64>,
        casters: &[Vertex],
        map_size: u32,
    ) -> ShadowFrustum {
        let direction = direction.normalize();
        let eye = centre - direction * (DEPTH / 2.0);
        // look_at_rh needs an up vector that is not along the view direction.
        let up = if direction.cross(&Vector3::y()).norm() > 1e-6 {
            Vector3::y()
        } else {
            Vector3::x()
        };
        let light_view = Isometry3::look_at_rh(&eye, &centre, &up);
        let mut bounds: Vec<(usize, Point3<f64>, Point3<f64>)> = Vec::new();
        for v in casters {
            let p = Point3::from(v.position.map(f64::from));
            let slot = v.body as usize;
            match bounds.iter_mut().find(|(s, _, _)| *s == slot) {
                Some((_, lo, hi)) => {
                    *lo = lo.inf(&p);
                    *hi = hi.sup(&p);
                }
                None => bounds.push((slot, p, p)),
            }
        }
        let casters = bounds
            .into_iter()
            .map(|(slot, lo, hi)| {
                let corner = |i: usize| {
                    Point3::new(
                        if i & 1 == 0 { lo.x } else { hi.x },
                        if i & 2 == 0 { lo.y } else { hi.y },
                        if i & 4 == 0 { lo.z } else { hi.z },
                    )
                };
                (slot, std::array::from_fn(corner))
            })
            .collect();
        ShadowFrustum {
            light_view,
            casters,
            map_size,
        }
    }

    /// The light's view-projection for bodies at `slot_poses` (`None`: not drawn, such as a
    /// removed mark cell): x and y over the fitted square -> [-1, 1], view z in [-DEPTH, 0] ->
    /// [0, 1] (wgpu's depth range).
    pub fn view_projection(&self, slot_poses: &[Option<Isometry3<f64>>]) -> Matrix4<f64> {
        let mut lo = Point3::new(f64::INFINITY, f64::INFINITY, 0.0);
        let mut hi = Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0);
        for (slot, corners) in &self.casters {
            let Some(Some(pose)) = slot_poses.get(*slot) else {
                continue;
            };
            let to_light = self.light_view * pose;
            for c in corners {
                let p = to_light * c;
                lo = lo.inf(&p);
                hi = hi.sup(&p);
            }
        }
        if !lo.x.is_finite() {
            // Nothing casts a shadow: any square will do.
            lo = Point3::new(-1.0, -1.0, 0.0);
            hi = Point3::new(1.0, 1.0, 0.0);
        }
        let needed = (hi.x - lo.x).max(hi.y - lo.y) + 2.0 * MARGIN;
        let side = (needed / SIDE_STEP).ceil().max(1.0) * SIDE_STEP;
        let texel = side / self.map_size as f64;
        // Snapped to whole texels; the half texel of slack this leaves is inside the margin.
        let snap = |v: f64| (v / texel).round() * texel;
        let (cx, cy) = (snap((lo.x + hi.x) / 2.0), snap((lo.y + hi.y) / 2.0));
        let half = side / 2.0;
        #[rustfmt::skip]
        let ortho = Matrix4::new(
            1.0 / half, 0.0, 0.0, -cx / half,
            0.0, 1.0 / half, 0.0, -cy / half,
            0.0, 0.0, -1.0 / DEPTH, 0.0,
            0.0, 0.0, 0.0, 1.0,
        );
        ortho * self.light_view.to_homogeneous()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(body: u32, half: f32) -> Vec<Vertex> {
        (0..8)
            .map(|i| {
                let s = |b: usize| if i & b == 0 { -half } else { half };
                Vertex {
                    position: [s(1), s(2), s(4)],
                    normal: [0.0, 0.0, 1.0],
                    color: 0,
                    body,
                    segment: 0,
                    material: 0,
                }
            })
            .collect()
    }

    fn ndc(m: &Matrix4<f64>, p: Point3<f64>) -> Point3<f64> {
        Point3::from_homogeneous(m * p.to_homogeneous()).unwrap()
    }

    fn two_cubes(half: [f32; 2]) -> Vec<Vertex> {
        let mut casters = cube(0, half[0]);
        casters.extend(cube(1, half[1]));
        casters
    }

    #[test]
    fn every_caster_lands_on_the_map_and_fills_most_of_it() {
        let casters = two_cubes([0.1, 0.05]);
        let light = Vector3::new(0.2, 0.1, -1.0);
        let frustum = ShadowFrustum::new(Point3::origin(), light, &casters, 256);
        let poses = [
            Some(Isometry3::translation(0.4, -0.3, 0.8)),
            Some(Isometry3::translation(-0.5, 0.6, 1.1)),
        ];
        let m = frustum.view_projection(&poses);
        let mut extent: f64 = 0.0;
        for v in &casters {
            let p = poses[v.body as usize].unwrap() * Point3::from(v.position.map(f64::from));
            let q = ndc(&m, p);
            assert!(q.x.abs() < 1.0 && q.y.abs() < 1.0, "{p} -> {q}");
            assert!((0.0..1.0).contains(&q.z), "{p} -> depth {}", q.z);
            extent = extent.max(q.x.abs()).max(q.y.abs());
        }
        // About 1.1 m of casters in a square rounded up by at most one step.
        assert!(
            extent > 0.7,
            "the casters use only {extent} of the map's half-width"
        );
    }

    #[test]
    fn a_moving_body_leaves_a_still_bodys_texels_in_place() {
        let casters = two_cubes([0.1, 0.05]);
        let light = Vector3::new(0.3, 0.0, -1.0);
        let frustum = ShadowFrustum::new(Point3::origin(), light, &casters, 512);
        let still = Isometry3::translation(0.0, 0.0, 0.8);
        let texel_of = |m: &Matrix4<f64>| {
            let q = ndc(m, still * Point3::new(0.1, 0.1, 0.1));
            ((q.x + 1.0) / 2.0 * 512.0, (q.y + 1.0) / 2.0 * 512.0)
        };
        let at = |x: f64| {
            let mover = Isometry3::translation(x, 0.2, 0.9);
            frustum.view_projection(&[Some(still), Some(mover)])
        };
        let (before, after) = (at(0.5), at(0.505));
        assert_eq!(before[(0, 0)], after[(0, 0)], "5 mm keeps the fit's side");
        let (a, b) = (texel_of(&before), texel_of(&after));
        // The same side and a centre moved by whole texels: the still corner sits at the same
        // place within its texel.
        let whole = |d: f64| (d - d.round()).abs() < 1e-6;
        assert!(whole(a.0 - b.0) && whole(a.1 - b.1), "{a:?} -> {b:?}");
        assert!(
            (a.0 - b.0).abs() > 0.5,
            "the fit's centre moved with the body"
        );
    }

    #[test]
    fn a_hidden_slot_is_left_out_of_the_fit() {
        let casters = two_cubes([0.1, 0.1]);
        let light = Vector3::new(0.0, 0.0, -1.0);
        let frustum = ShadowFrustum::new(Point3::origin(), light, &casters, 256);
        let one = Some(Isometry3::translation(0.0, 0.0, 0.8));
        let far = Some(Isometry3::translation(3.0, 0.0, 0.8));
        let span = |m: &Matrix4<f64>| {
            let (a, b) = (Point3::new(-0.1, -0.1, 0.7), Point3::new(0.1, 0.1, 0.7));
            (ndc(m, a) - ndc(m, b)).xy().norm()
        };
        let without = span(&frustum.view_projection(&[one, None]));
        let with = span(&frustum.view_projection(&[one, far]));
        assert!(
            without > 5.0 * with,
            "{without} vs {with}: the hidden slot widened the fit"
        );
    }
}
