//! The scene's triangles in an obvhs CWBVH, with what a hit needs for shading.

use glam::{Vec2, Vec3, Vec3A};
use obvhs::cwbvh::{builder::build_cwbvh_from_tris, CwBvh};
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

use ssro_core::{Result, Scene};

/// Per-triangle shading data, stored in BVH order beside the triangles.
#[derive(Clone, Copy, Debug)]
struct TriInfo {
    normals: [Vec3; 3],
    material: u32,
    double_sided: bool,
}

/// A closest hit: distance along the ray, the interpolated shading normal (reversed on
/// back faces of double-sided materials) and the material.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Distance along the (unit) ray direction.
    pub t: f32,
    /// World-space unit shading normal.
    pub normal: Vec3,
    /// Material index.
    pub material: u32,
}

/// A bounding volume hierarchy over every triangle of a scene (world space).
pub struct SceneBvh {
    bvh: CwBvh,
    /// Triangles in BVH primitive order, so traversal reads them directly.
    tris: Vec<Triangle>,
    info: Vec<TriInfo>,
}

impl SceneBvh {
    /// Builds the BVH (obvhs `medium_build`, parallel).
    pub fn build(scene: &Scene) -> Result<Self> {
        scene.validate()?;
        let mut tris = Vec::with_capacity(scene.triangle_count());
        let mut info = Vec::with_capacity(scene.triangle_count());
        for mesh in &scene.meshes {
            let material = &scene.materials[mesh.material as usize];
            for t in mesh.indices.chunks_exact(3) {
                let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
                tris.push(Triangle {
                    v0: mesh.positions[a].into(),
                    v1: mesh.positions[b].into(),
                    v2: mesh.positions[c].into(),
                });
                info.push(TriInfo {
                    normals: [mesh.normals[a], mesh.normals[b], mesh.normals[c]],
                    material: mesh.material,
                    double_sided: material.double_sided,
                });
            }
        }
        let bvh = build_cwbvh_from_tris(
            &tris,
            BvhBuildParams::medium_build(),
            &mut std::time::Duration::default(),
        );
        let tris = bvh
            .primitive_indices
            .iter()
            .map(|&i| tris[i as usize])
            .collect();
        let info = bvh
            .primitive_indices
            .iter()
            .map(|&i| info[i as usize])
            .collect();
        Ok(SceneBvh { bvh, tris, info })
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// The closest hit along `dir` (unit) from `origin` with `tmin < t <= tmax`.
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> Option<Hit> {
        let ray = Ray::new(origin.into(), dir.into(), tmin, tmax);
        let mut hit = RayHit::none();
        if !self
            .bvh
            .ray_traverse(ray, &mut hit, |r, id| self.tris[id].intersect(r))
        {
            return None;
        }
        let id = hit.primitive_id as usize;
        let tri = &self.tris[id];
        let info = &self.info[id];
        let p: Vec3A = Vec3A::from(origin) + Vec3A::from(dir) * hit.t;
        let bary = barycentric(tri, p);
        let mut n = (info.normals[0] * (1.0 - bary.x - bary.y)
            + info.normals[1] * bary.x
            + info.normals[2] * bary.y)
            .normalize_or_zero();
        let geometric = Vec3::from(tri.compute_normal());
        if n == Vec3::ZERO {
            n = geometric;
        }
        // A back face: glTF reverses the normal of double-sided materials.
        if info.double_sided && geometric.dot(dir) > 0.0 {
            n = -n;
        }
        Some(Hit {
            t: hit.t,
            normal: n,
            material: info.material,
        })
    }

    /// Whether anything lies along `dir` (unit) from `origin` within `tmin < t <= tmax`.
    pub fn any_hit(&self, origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> bool {
        let ray = Ray::new(origin.into(), dir.into(), tmin, tmax);
        !self
            .bvh
            .ray_traverse_miss(ray, |r, id| self.tris[id].intersect(r))
    }
}

/// Barycentric coordinates `(b1, b2)` of point `p` (on the triangle's plane) with respect
/// to `v1` and `v2`.
fn barycentric(t: &Triangle, p: Vec3A) -> Vec2 {
    let (e1, e2, d) = (t.v1 - t.v0, t.v2 - t.v0, p - t.v0);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (d1, d2) = (d.dot(e1), d.dot(e2));
    let det = d11 * d22 - d12 * d12;
    if det.abs() <= f32::MIN_POSITIVE {
        return Vec2::ZERO;
    }
    Vec2::new((d22 * d1 - d12 * d2) / det, (d11 * d2 - d12 * d1) / det).clamp(Vec2::ZERO, Vec2::ONE)
}
