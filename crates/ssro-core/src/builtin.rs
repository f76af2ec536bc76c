//! Content made in code, so the project runs with no files: scenes reachable as
//! `builtin:NAME` and a procedural sky as `builtin:sky`.
//!
//! - `builtin:nave`: a cathedral-like interior open to the sky: a mirror floor, two
//!   arcades of columns with arches, transverse ribs over the nave, low aisle walls, an
//!   apse wall, and one thin column standing in front of the floor (the method's known
//!   weak spot: SSRO treats it as infinitely thick).
//! - `builtin:knot`: a chrome (2,3) torus knot above a mirror floor; it occludes itself.
//! - `builtin:boxes`: boxes on a floor seen steeply from above, where the height-field
//!   assumption holds (used to check SSRO against the ray-traced reference).

use std::f32::consts::{PI, TAU};

use glam::{Vec2, Vec3};

use crate::envmap::EnvMap;
use crate::scene::{Material, Mesh, Scene, SceneCamera};
use crate::{Error, Result};

/// Names accepted after `builtin:` for scenes.
pub const SCENES: [&str; 3] = ["nave", "knot", "boxes"];
/// Names accepted after `builtin:` for environments.
pub const ENVIRONMENTS: [&str; 1] = ["sky"];

/// A built-in scene with the occlusion radius it is meant to be rendered with.
#[derive(Clone, Debug)]
pub struct BuiltinScene {
    /// The geometry, materials and camera.
    pub scene: Scene,
    /// The world-space occlusion radius that suits the scene's scale.
    pub radius: f32,
}

/// Builds the built-in scene `name` (without the `builtin:` prefix).
pub fn scene(name: &str) -> Result<BuiltinScene> {
    match name {
        "nave" => Ok(nave()),
        "knot" => Ok(knot()),
        "boxes" => Ok(boxes()),
        _ => Err(Error::UnknownBuiltin {
            name: name.to_owned(),
            known: SCENES.map(|s| format!("builtin:{s}")).join(", "),
        }),
    }
}

/// Builds the built-in environment `name` (without the `builtin:` prefix).
pub fn environment(name: &str) -> Result<EnvMap> {
    match name {
        "sky" => sky(512, 256),
        _ => Err(Error::UnknownBuiltin {
            name: name.to_owned(),
            known: ENVIRONMENTS.map(|s| format!("builtin:{s}")).join(", "),
        }),
    }
}

/// Radiance of the procedural sky in a unit world direction: a blue zenith fading to a
/// pale horizon, a warm sun, and a mid-grey ground, so that a mirror floor's
/// reflection stands clearly apart from the DARK of occlusion.
pub fn sky_radiance(d: Vec3) -> Vec3 {
    let sun = Vec3::new(-0.45, 0.55, -0.70).normalize();
    let zenith = Vec3::new(0.18, 0.38, 0.95);
    let horizon = Vec3::new(0.95, 0.92, 0.85);
    let ground = Vec3::new(0.35, 0.32, 0.28);
    let base = if d.y >= 0.0 {
        horizon.lerp(zenith, d.y.powf(0.5))
    } else {
        horizon.lerp(ground, (-d.y * 8.0).min(1.0))
    };
    let cos_sun = d.dot(sun).max(0.0);
    base + Vec3::new(1.0, 0.85, 0.6) * (40.0 * cos_sun.powf(800.0) + 0.4 * cos_sun.powf(12.0))
}

/// The procedural sky baked into an equirectangular map.
pub fn sky(width: u32, height: u32) -> Result<EnvMap> {
    EnvMap::from_fn(width, height, sky_radiance)
}

/// The material `--floor` and the built-ins use for floors: a slightly tinted mirror.
pub fn floor_material() -> Material {
    Material {
        name: "floor".into(),
        base_color: Vec3::new(0.80, 0.80, 0.82),
        metallic: 1.0,
        roughness: 0.05,
        double_sided: true,
    }
}

/// Accumulates vertices and triangles of one mesh.
#[derive(Default)]
struct Builder {
    mesh: Mesh,
}

impl Builder {
    fn vertex(&mut self, p: Vec3, n: Vec3) -> u32 {
        self.mesh.positions.push(p);
        self.mesh.normals.push(n.normalize());
        (self.mesh.positions.len() - 1) as u32
    }

    /// A flat quad `a b c d` (in order around its edge) with normal `n`.
    fn quad(&mut self, [a, b, c, d]: [Vec3; 4], n: Vec3) {
        let i = [a, b, c, d].map(|p| self.vertex(p, n));
        self.mesh
            .indices
            .extend([i[0], i[1], i[2], i[0], i[2], i[3]]);
    }

    /// A grid of `(cols+1) x (rows+1)` vertices from `f(s, t) -> (position, normal)`,
    /// `s, t` in [0, 1].
    fn grid(&mut self, cols: u32, rows: u32, f: impl Fn(f32, f32) -> (Vec3, Vec3)) {
        let base = self.mesh.positions.len() as u32;
        for r in 0..=rows {
            for c in 0..=cols {
                let (p, n) = f(c as f32 / cols as f32, r as f32 / rows as f32);
                self.vertex(p, n);
            }
        }
        let stride = cols + 1;
        for r in 0..rows {
            for c in 0..cols {
                let i = base + r * stride + c;
                self.mesh
                    .indices
                    .extend([i, i + 1, i + stride + 1, i, i + stride + 1, i + stride]);
            }
        }
    }

    /// Orients every triangle so that its winding agrees with its vertex normals
    /// (counter-clockwise = front, as glTF has it), whichever way it was emitted.
    fn finish(mut self, name: &str, material: u32) -> Mesh {
        let m = &mut self.mesh;
        for t in m.indices.chunks_exact_mut(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
            let geometric =
                (m.positions[b] - m.positions[a]).cross(m.positions[c] - m.positions[a]);
            if geometric.dot(m.normals[a] + m.normals[b] + m.normals[c]) < 0.0 {
                t.swap(1, 2);
            }
        }
        Mesh {
            name: name.to_owned(),
            material,
            ..self.mesh
        }
    }
}

/// A horizontal square facing +Y, centred at `(centre.x, y, centre.y)` with half-size `half`.
pub fn quad_y(name: &str, centre: Vec2, half: f32, y: f32, material: u32) -> Mesh {
    let mut b = Builder::default();
    let (x0, x1, z0, z1) = (
        centre.x - half,
        centre.x + half,
        centre.y - half,
        centre.y + half,
    );
    b.quad(
        [
            Vec3::new(x0, y, z1),
            Vec3::new(x1, y, z1),
            Vec3::new(x1, y, z0),
            Vec3::new(x0, y, z0),
        ],
        Vec3::Y,
    );
    b.finish(name, material)
}

/// An axis-aligned box with flat faces.
fn cuboid(b: &mut Builder, lo: Vec3, hi: Vec3) {
    let c = |x: bool, y: bool, z: bool| {
        Vec3::new(
            if x { hi.x } else { lo.x },
            if y { hi.y } else { lo.y },
            if z { hi.z } else { lo.z },
        )
    };
    let (f, t) = (false, true);
    b.quad([c(t, f, f), c(t, t, f), c(t, t, t), c(t, f, t)], Vec3::X);
    b.quad([c(f, f, t), c(f, t, t), c(f, t, f), c(f, f, f)], -Vec3::X);
    b.quad([c(f, t, t), c(t, t, t), c(t, t, f), c(f, t, f)], Vec3::Y);
    b.quad([c(f, f, f), c(t, f, f), c(t, f, t), c(f, f, t)], -Vec3::Y);
    b.quad([c(f, f, t), c(t, f, t), c(t, t, t), c(f, t, t)], Vec3::Z);
    b.quad([c(t, f, f), c(f, f, f), c(f, t, f), c(t, t, f)], -Vec3::Z);
}

/// A vertical cylinder with smooth sides and flat caps.
fn cylinder(b: &mut Builder, base: Vec3, radius: f32, height: f32, segments: u32) {
    b.grid(segments, 1, |s, t| {
        let a = -s * TAU;
        let n = Vec3::new(a.cos(), 0.0, a.sin());
        (base + n * radius + Vec3::Y * (t * height), n)
    });
    for (y, n) in [(height, Vec3::Y), (0.0, -Vec3::Y)] {
        let centre = b.vertex(base + Vec3::Y * y, n);
        let ring: Vec<u32> = (0..segments)
            .map(|i| {
                let a = i as f32 / segments as f32 * TAU;
                b.vertex(base + Vec3::new(a.cos() * radius, y, a.sin() * radius), n)
            })
            .collect();
        for i in 0..segments as usize {
            let (p, q) = (ring[i], ring[(i + 1) % ring.len()]);
            b.mesh.indices.extend([centre, p, q]);
        }
    }
}

/// A semicircular arch: a half annulus in the plane spanned by `across` and +Y, centred at
/// `centre`, extruded `depth` along `along = across x Y`'s direction (both ways by half).
fn arch(b: &mut Builder, centre: Vec3, across: Vec3, r_in: f32, r_out: f32, depth: f32, segs: u32) {
    let along = across.cross(Vec3::Y).normalize() * (depth * 0.5);
    let ring = |a: f32| across * a.cos() + Vec3::Y * a.sin();
    // Outer surface (extrados), normals outward.
    b.grid(segs, 1, |s, t| {
        let d = ring(s * PI);
        (centre + d * r_out + along * (1.0 - 2.0 * t), d)
    });
    // Inner surface (intrados), normals toward the centre.
    b.grid(segs, 1, |s, t| {
        let d = ring(s * PI);
        (centre + d * r_in + along * (2.0 * t - 1.0), -d)
    });
    // The two flat faces.
    for side in [1.0f32, -1.0] {
        let n = along.normalize() * side;
        b.grid(segs, 1, |s, t| {
            let d = ring(if side > 0.0 { s } else { 1.0 - s } * PI);
            let r = r_in + (r_out - r_in) * t;
            (centre + d * r + along * side, n)
        });
    }
}

/// A tube of radius `r` around the closed curve `curve(t)`, `t` in [0, 1), with Frenet
/// frames (well defined for a torus knot, whose curvature never vanishes).
fn tube(b: &mut Builder, curve: impl Fn(f32) -> Vec3, r: f32, segs: u32, sides: u32) {
    let h = 1e-3;
    b.grid(segs, sides, |s, t| {
        let c = curve(s);
        let d1 = (curve(s + h) - curve(s - h)) / (2.0 * h);
        let d2 = (curve(s + h) - 2.0 * c + curve(s - h)) / (h * h);
        let tangent = d1.normalize();
        let normal = (d2 - tangent * d2.dot(tangent)).normalize();
        let binormal = tangent.cross(normal);
        let a = t * TAU;
        let n = normal * a.cos() + binormal * a.sin();
        (c + n * r, n)
    });
}

fn stone(name: &str) -> Material {
    Material {
        name: name.into(),
        base_color: Vec3::new(0.72, 0.66, 0.58),
        metallic: 0.0,
        roughness: 0.6,
        double_sided: true,
    }
}

fn metal(name: &str, color: Vec3) -> Material {
    Material {
        name: name.into(),
        base_color: color,
        metallic: 1.0,
        roughness: 0.05,
        double_sided: false,
    }
}

fn nave() -> BuiltinScene {
    let mut scene = Scene::default();
    let floor_m = scene.add_material(floor_material());
    let stone_m = scene.add_material(stone("stone"));
    let gold_m = scene.add_material(metal("gold", Vec3::new(1.0, 0.78, 0.34)));

    let mut floor = Builder::default();
    floor.quad(
        [
            Vec3::new(-14.0, 0.0, 6.0),
            Vec3::new(14.0, 0.0, 6.0),
            Vec3::new(14.0, 0.0, -6.0),
            Vec3::new(-14.0, 0.0, -6.0),
        ],
        Vec3::Y,
    );
    scene.meshes.push(floor.finish("floor", floor_m));

    let mut s = Builder::default();
    let xs: Vec<f32> = (0..7).map(|i| -9.0 + 3.0 * i as f32).collect();
    let (row_z, col_h) = (3.0, 5.0);
    for &x in &xs {
        for z in [-row_z, row_z] {
            cylinder(&mut s, Vec3::new(x, 0.0, z), 0.35, col_h, 32);
        }
        // Transverse rib over the nave, springing from the column tops.
        arch(
            &mut s,
            Vec3::new(x, col_h, 0.0),
            Vec3::Z,
            row_z - 0.35,
            row_z,
            0.5,
            48,
        );
    }
    // Arcades along both rows, column to column.
    for w in xs.windows(2) {
        for z in [-row_z, row_z] {
            let c = Vec3::new((w[0] + w[1]) * 0.5, col_h, z);
            arch(&mut s, c, Vec3::X, 1.5 - 0.35, 1.5, 0.5, 32);
        }
    }
    // Low aisle walls and the apse wall.
    cuboid(
        &mut s,
        Vec3::new(-14.0, 0.0, 5.8),
        Vec3::new(14.0, 2.5, 6.0),
    );
    cuboid(
        &mut s,
        Vec3::new(-14.0, 0.0, -6.0),
        Vec3::new(14.0, 2.5, -5.8),
    );
    cuboid(
        &mut s,
        Vec3::new(11.5, 0.0, -6.0),
        Vec3::new(12.0, 7.0, 6.0),
    );
    scene.meshes.push(s.finish("stonework", stone_m));

    // The thin column in front of the floor: SSRO's infinitely thick depth samples
    // make it cast a far longer reflection shadow than the ray-traced reference.
    let mut thin = Builder::default();
    cylinder(&mut thin, Vec3::new(-6.5, 0.0, 0.8), 0.06, 3.5, 16);
    scene.meshes.push(thin.finish("thin column", gold_m));

    scene.camera = Some(SceneCamera {
        eye: Vec3::new(-12.5, 2.2, -0.4),
        target: Vec3::new(8.0, 1.2, 0.0),
        up: Vec3::Y,
        fov_y_deg: 60.0,
    });
    BuiltinScene { scene, radius: 6.0 }
}

fn knot() -> BuiltinScene {
    let mut scene = Scene::default();
    let floor_m = scene.add_material(floor_material());
    let chrome_m = scene.add_material(metal("chrome", Vec3::new(0.95, 0.93, 0.88)));
    scene
        .meshes
        .push(quad_y("floor", Vec2::ZERO, 12.0, 0.0, floor_m));
    let mut k = Builder::default();
    let (p, q) = (2.0f32, 3.0f32);
    let centre = Vec3::new(0.0, 2.6, 0.0);
    tube(
        &mut k,
        |t| {
            let a = t * TAU;
            let r = 1.6 + 0.7 * (q * a).cos();
            centre
                + Vec3::new(
                    r * (p * a).cos(),
                    0.7 * (q * a).sin() * 1.6,
                    r * (p * a).sin(),
                )
        },
        0.42,
        384,
        32,
    );
    scene.meshes.push(k.finish("knot", chrome_m));
    scene.camera = Some(SceneCamera {
        eye: Vec3::new(6.5, 4.8, 6.5),
        target: Vec3::new(0.0, 2.0, 0.0),
        up: Vec3::Y,
        fov_y_deg: 45.0,
    });
    BuiltinScene { scene, radius: 4.0 }
}

fn boxes() -> BuiltinScene {
    let mut scene = Scene::default();
    let floor_m = scene.add_material(floor_material());
    let box_m = scene.add_material(metal("steel", Vec3::new(0.7, 0.72, 0.75)));
    scene
        .meshes
        .push(quad_y("floor", Vec2::ZERO, 8.0, 0.0, floor_m));
    let mut b = Builder::default();
    cuboid(&mut b, Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 1.5, 1.0));
    cuboid(&mut b, Vec3::new(2.0, 0.0, -2.5), Vec3::new(3.0, 0.8, -1.5));
    cuboid(&mut b, Vec3::new(-3.2, 0.0, 1.2), Vec3::new(-2.2, 2.0, 2.2));
    scene.meshes.push(b.finish("boxes", box_m));
    scene.camera = Some(SceneCamera {
        eye: Vec3::new(0.0, 14.0, 5.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y_deg: 40.0,
    });
    BuiltinScene {
        scene,
        radius: f32::INFINITY,
    }
}
