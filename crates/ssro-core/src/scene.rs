//! Scenes: triangle meshes in world space with per-vertex normals, their materials,
//! and an optional camera, loaded from glTF 2.0 or made in code ([`crate::builtin`]).
//!
//! Node transforms are applied at load time, so every [`Mesh`] is in world space and a
//! backend only ever sees triangles.

use std::path::Path;

use glam::{Mat3, Mat4, Vec3};

use crate::camera::Camera;
use crate::{Error, Result};

/// A mirror-capable material (glTF's metallic-roughness model, constant factors).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Name from the file, or one made up for built-ins.
    pub name: String,
    /// Linear base colour.
    pub base_color: Vec3,
    /// Metalness in [0, 1].
    pub metallic: f32,
    /// Perceptual roughness in [0, 1]. Recorded, but the composite treats every
    /// surface as a mirror, as the paper does.
    pub roughness: f32,
    /// glTF `doubleSided`: back faces show their reversed normal.
    pub double_sided: bool,
}

impl Default for Material {
    /// glTF's default material: white, fully metallic, fully rough, single-sided.
    fn default() -> Self {
        Material {
            name: "default".into(),
            base_color: Vec3::ONE,
            metallic: 1.0,
            roughness: 1.0,
            double_sided: false,
        }
    }
}

impl Material {
    /// Diffuse albedo: `base_color * (1 - metallic)`.
    pub fn albedo(&self) -> Vec3 {
        self.base_color * (1.0 - self.metallic)
    }

    /// Normal-incidence reflectance: 0.04 for dielectrics, the base colour for metals.
    pub fn f0(&self) -> Vec3 {
        Vec3::splat(0.04).lerp(self.base_color, self.metallic)
    }
}

/// One indexed triangle mesh in world space.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Name from the file (mesh name and primitive index), or made up for built-ins.
    pub name: String,
    /// World-space vertex positions.
    pub positions: Vec<Vec3>,
    /// World-space unit vertex normals, one per position.
    pub normals: Vec<Vec3>,
    /// Counter-clockwise triangles (front faces), three indices each.
    pub indices: Vec<u32>,
    /// Index into [`Scene::materials`].
    pub material: u32,
}

/// The largest magnitude of a position's coordinate that [`Mesh::validate`] takes. The
/// BVH's arithmetic squares extents: at 3e19 (where a square passes `f32::MAX`) obvhs's
/// build panicked in a test, at 1e19 it did not; 1e18 leaves a margin.
pub const MAX_COORDINATE: f32 = 1e18;

impl Mesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Checks indices, finiteness (positions within [`MAX_COORDINATE`]) and that normals
    /// match positions.
    pub fn validate(&self, materials: usize) -> Result<()> {
        let bad = |m: String| Error::EmptyScene(format!("mesh `{}`: {m}", self.name));
        if !self.indices.len().is_multiple_of(3) {
            return Err(bad("index count is not a multiple of 3".into()));
        }
        if self.normals.len() != self.positions.len() {
            return Err(bad("normal and position counts differ".into()));
        }
        if let Some(i) = self
            .indices
            .iter()
            .find(|&&i| i as usize >= self.positions.len())
        {
            return Err(bad(format!("index {i} out of range")));
        }
        if self
            .positions
            .iter()
            .chain(&self.normals)
            .any(|p| !p.is_finite())
        {
            return Err(bad("a position or normal is not finite".into()));
        }
        if let Some(p) = self
            .positions
            .iter()
            .find(|p| p.abs().max_element() > MAX_COORDINATE)
        {
            return Err(bad(format!(
                "position {p} lies beyond {MAX_COORDINATE:e} on an axis"
            )));
        }
        if self.material as usize >= materials {
            return Err(bad(format!("material {} out of range", self.material)));
        }
        Ok(())
    }

    /// Replaces the normals with smooth area-weighted vertex normals (for meshes
    /// that have none). Vertices no triangle uses get +Y.
    pub fn compute_normals(&mut self) {
        let mut acc = vec![Vec3::ZERO; self.positions.len()];
        for t in self.indices.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| self.positions[i as usize]);
            // The cross product's length is twice the area: area weighting for free.
            let n = (b - a).cross(c - a);
            for &i in t {
                acc[i as usize] += n;
            }
        }
        self.normals = acc
            .into_iter()
            .map(|n| n.try_normalize().unwrap_or(Vec3::Y))
            .collect();
    }

    /// Splits every triangle into four at its edge midpoints (normals interpolated and
    /// renormalized): the same surface with four times the triangles, for measuring how
    /// costs follow scene size.
    pub fn subdivide(&mut self) {
        let mut mid = std::collections::HashMap::new();
        let mut indices = Vec::with_capacity(self.indices.len() * 4);
        let tris: Vec<[u32; 3]> = self
            .indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect();
        for [a, b, c] in tris {
            let mut m = |i: u32, j: u32| -> u32 {
                *mid.entry((i.min(j), i.max(j))).or_insert_with(|| {
                    let p = (self.positions[i as usize] + self.positions[j as usize]) * 0.5;
                    let n = (self.normals[i as usize] + self.normals[j as usize])
                        .normalize_or(self.normals[i as usize]);
                    self.positions.push(p);
                    self.normals.push(n);
                    (self.positions.len() - 1) as u32
                })
            };
            let (ab, bc, ca) = (m(a, b), m(b, c), m(c, a));
            indices.extend([a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca]);
        }
        self.indices = indices;
    }

    /// Applies a world transform: positions by `m`, normals by its inverse transpose;
    /// a mirroring transform also reverses the winding so front faces stay front faces.
    pub fn transform(&mut self, m: Mat4) {
        let nm = Mat3::from_mat4(m).inverse().transpose();
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        for n in &mut self.normals {
            *n = (nm * *n).try_normalize().unwrap_or(Vec3::Y);
        }
        if Mat3::from_mat4(m).determinant() < 0.0 {
            for t in self.indices.chunks_exact_mut(3) {
                t.swap(1, 2);
            }
        }
    }
}

/// A camera stored in a scene file: a pose and a vertical field of view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneCamera {
    /// Eye position.
    pub eye: Vec3,
    /// A point straight ahead.
    pub target: Vec3,
    /// Up direction.
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
}

/// Everything a backend renders.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// World-space meshes.
    pub meshes: Vec<Mesh>,
    /// Materials referenced by [`Mesh::material`].
    pub materials: Vec<Material>,
    /// The first camera of the file's default scene, if it has one.
    pub camera: Option<SceneCamera>,
}

impl Scene {
    /// Total triangle count.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(Mesh::triangle_count).sum()
    }

    /// Axis-aligned bounds `(min, max)` of every vertex; `None` for an empty scene.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.meshes.iter().flat_map(|m| m.positions.iter());
        let first = *it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p))))
    }

    /// Checks every mesh and that there is at least one triangle.
    pub fn validate(&self) -> Result<()> {
        for m in &self.meshes {
            m.validate(self.materials.len())?;
        }
        if self.triangle_count() == 0 {
            return Err(Error::EmptyScene("the scene has no triangles".into()));
        }
        Ok(())
    }

    /// Adds a material and returns its index.
    pub fn add_material(&mut self, m: Material) -> u32 {
        self.materials.push(m);
        (self.materials.len() - 1) as u32
    }

    /// Adds a large reflective floor quad just under the scene's bounds (for models that
    /// have none, such as the dragon): it extends 4 times the bounds' horizontal
    /// size in every direction.
    pub fn add_floor(&mut self) -> Result<()> {
        let (lo, hi) = self
            .bounds()
            .ok_or_else(|| Error::EmptyScene("cannot add a floor to an empty scene".into()))?;
        let c = (lo + hi) * 0.5;
        let e = (hi - lo).max_element().max(1e-6) * 4.0;
        let material = self.add_material(crate::builtin::floor_material());
        self.meshes.push(crate::builtin::quad_y(
            "floor",
            glam::Vec2::new(c.x, c.z),
            e,
            lo.y,
            material,
        ));
        Ok(())
    }

    /// The camera to render with: the file's own camera if it has one, else one that
    /// frames the bounds from a three-quarter view above.
    pub fn default_camera(&self, width: u32, height: u32) -> Result<Camera> {
        let (lo, hi) = self
            .bounds()
            .ok_or_else(|| Error::EmptyScene("nothing to frame".into()))?;
        let radius = ((hi - lo).length() * 0.5).max(1e-6);
        let centre = (lo + hi) * 0.5;
        let (eye, target, up, fov) = match self.camera {
            Some(c) => (c.eye, c.target, c.up, c.fov_y_deg),
            None => {
                let fov = 45.0f32;
                let dist = radius / (fov.to_radians() * 0.5).sin();
                let dir = Vec3::new(1.0, 0.7, 1.0).normalize();
                (centre + dir * dist, centre, Vec3::Y, fov)
            }
        };
        let far = (eye - centre).length() + radius * 2.0;
        let cam = Camera {
            eye,
            target,
            up,
            fov_y_deg: fov,
            near: (far * 1e-4).max(1e-4),
            far,
            width,
            height,
        };
        cam.validate()?;
        Ok(cam)
    }

    /// Loads every mesh primitive of every node of a glTF 2.0 file's default scene
    /// (`.gltf` with its buffers, or `.glb`). Normals are computed where missing, node
    /// transforms applied, and the first camera found becomes [`Scene::camera`].
    /// Textures are ignored: materials use their constant factors.
    pub fn load_gltf(path: &Path) -> Result<Self> {
        let gerr = |message: String| Error::Gltf {
            path: path.to_owned(),
            message,
        };
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        let gltf::Gltf { document, blob } =
            gltf::Gltf::from_slice(&bytes).map_err(|e| gerr(e.to_string()))?;
        check_buffer_uris(&document).map_err(gerr)?;
        let buffers = gltf::import_buffers(&document, path.parent(), blob)
            .map_err(|e| gerr(format!("buffers: {e}")))?;

        let mut scene = Scene::default();
        for m in document.materials() {
            let pbr = m.pbr_metallic_roughness();
            let [r, g, b, _] = pbr.base_color_factor();
            scene.materials.push(Material {
                name: m.name().unwrap_or("unnamed").to_owned(),
                base_color: Vec3::new(r, g, b),
                metallic: pbr.metallic_factor(),
                roughness: pbr.roughness_factor(),
                double_sided: m.double_sided(),
            });
        }
        let default_material = scene.materials.len() as u32;
        scene.materials.push(Material::default());

        let root = document
            .default_scene()
            .or_else(|| document.scenes().next())
            .ok_or_else(|| gerr("the file has no scene".into()))?;
        let mut stack: Vec<(gltf::Node, Mat4)> =
            root.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
        let mut visited = 0usize;
        while let Some((node, parent)) = stack.pop() {
            visited += 1;
            if visited > document.nodes().len() * 64 + 1024 {
                return Err(gerr("node hierarchy is cyclic or too deep".into()));
            }
            let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
            if !world.is_finite() {
                return Err(gerr(format!(
                    "node {} has a non-finite transform",
                    node.index()
                )));
            }
            if let (Some(cam), None) = (node.camera(), scene.camera) {
                if let gltf::camera::Projection::Perspective(p) = cam.projection() {
                    let eye = world.transform_point3(Vec3::ZERO);
                    let fwd = world.transform_vector3(-Vec3::Z);
                    let up = world.transform_vector3(Vec3::Y);
                    scene.camera = Some(SceneCamera {
                        eye,
                        target: eye + fwd,
                        up,
                        fov_y_deg: p.yfov().to_degrees(),
                    });
                }
            }
            if let Some(mesh) = node.mesh() {
                for prim in mesh.primitives() {
                    if prim.mode() != gltf::mesh::Mode::Triangles {
                        continue; // points and lines have no surface to reflect
                    }
                    let mut m = read_primitive(&prim, &buffers).map_err(&gerr)?;
                    m.name = format!("{}#{}", mesh.name().unwrap_or("mesh"), prim.index());
                    m.material = prim
                        .material()
                        .index()
                        .map_or(default_material, |i| i as u32);
                    m.transform(world);
                    scene.meshes.push(m);
                }
            }
            stack.extend(node.children().map(|c| (c, world)));
        }
        scene.validate().map_err(|e| gerr(e.to_string()))?;
        Ok(scene)
    }
}

/// Checks that every buffer's relative URI (one without a scheme, the kind gltf
/// percent-decodes) decodes to UTF-8: gltf's import panics on one that does not (it
/// unwraps the decoding).
fn check_buffer_uris(document: &gltf::Document) -> Result<(), String> {
    for b in document.buffers() {
        let gltf::buffer::Source::Uri(uri) = b.source() else {
            continue;
        };
        if uri.contains(':') {
            continue;
        }
        // gltf's own decoding, which it unwraps.
        if urlencoding::decode(uri).is_err() {
            return Err(format!(
                "buffer {}: its URI {uri:?} does not decode to UTF-8",
                b.index()
            ));
        }
    }
    Ok(())
}

/// Checks that an accessor's bytes lie inside its buffer, so that a truncated or
/// corrupted file is an error here rather than a panic in the reader.
fn check_accessor(acc: &gltf::Accessor, buffers: &[gltf::buffer::Data]) -> Result<(), String> {
    if acc.sparse().is_some() {
        return Err(format!(
            "accessor {}: sparse accessors are not supported",
            acc.index()
        ));
    }
    let view = acc
        .view()
        .ok_or_else(|| format!("accessor {} has no buffer view", acc.index()))?;
    let buf = buffers
        .get(view.buffer().index())
        .ok_or_else(|| format!("buffer {} missing", view.buffer().index()))?;
    // glTF asks for at least one element (and gltf's reader counts down from it).
    if acc.count() == 0 {
        return Err(format!("accessor {} has no elements", acc.index()));
    }
    let elem = acc.size();
    let stride = view.stride().unwrap_or(elem);
    // A stride shorter than an element overlaps them (and gltf's reader panics).
    if stride < elem {
        return Err(format!(
            "accessor {}: a stride of {stride} bytes for elements of {elem}",
            acc.index()
        ));
    }
    let need = (acc.count() - 1)
        .checked_mul(stride)
        .and_then(|v| v.checked_add(elem))
        .ok_or_else(|| format!("accessor {} overflows", acc.index()))?;
    let end = acc.offset().checked_add(need);
    let view_end = view.offset().checked_add(view.length());
    if end.is_none_or(|e| e > view.length()) || view_end.is_none_or(|e| e > buf.len()) {
        return Err(format!(
            "accessor {} needs {} bytes at {} in a view of {} bytes (buffer {} bytes): truncated?",
            acc.index(),
            need,
            acc.offset(),
            view.length(),
            buf.len()
        ));
    }
    Ok(())
}

fn read_primitive(prim: &gltf::Primitive, buffers: &[gltf::buffer::Data]) -> Result<Mesh, String> {
    use gltf::accessor::{DataType, Dimensions};
    let pos_acc = prim
        .get(&gltf::Semantic::Positions)
        .ok_or("a triangle primitive has no POSITION")?;
    if pos_acc.data_type() != DataType::F32 || pos_acc.dimensions() != Dimensions::Vec3 {
        return Err("POSITION must be float VEC3".into());
    }
    check_accessor(&pos_acc, buffers)?;
    let normal_acc = prim.get(&gltf::Semantic::Normals);
    if let Some(acc) = &normal_acc {
        if acc.data_type() != DataType::F32 || acc.dimensions() != Dimensions::Vec3 {
            return Err("NORMAL must be float VEC3".into());
        }
        check_accessor(acc, buffers)?;
        if acc.count() != pos_acc.count() {
            return Err("NORMAL and POSITION counts differ".into());
        }
    }
    if let Some(acc) = prim.indices() {
        // Unsigned scalars only (gltf's reader panics on any other type).
        let unsigned = matches!(
            acc.data_type(),
            DataType::U8 | DataType::U16 | DataType::U32
        );
        if !unsigned || acc.dimensions() != Dimensions::Scalar {
            return Err(format!(
                "indices must be unsigned scalars, accessor {} is {:?} {:?}",
                acc.index(),
                acc.data_type(),
                acc.dimensions()
            ));
        }
        check_accessor(&acc, buffers)?;
    }
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<Vec3> = reader
        .read_positions()
        .ok_or("cannot read POSITION")?
        .map(Vec3::from_array)
        .collect();
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..positions.len() as u32).collect(),
    };
    if !indices.len().is_multiple_of(3) {
        return Err(format!(
            "{} indices is not a whole number of triangles",
            indices.len()
        ));
    }
    if let Some(i) = indices.iter().find(|&&i| i as usize >= positions.len()) {
        return Err(format!(
            "index {i} out of range of {} vertices",
            positions.len()
        ));
    }
    if positions.iter().any(|p| !p.is_finite()) {
        return Err("a position is not finite".into());
    }
    let mut mesh = Mesh {
        positions,
        indices,
        ..Default::default()
    };
    match reader.read_normals() {
        Some(ns) => {
            mesh.normals = ns.map(Vec3::from_array).collect();
            // Zero or non-finite normals in a file are repaired from the geometry.
            if mesh
                .normals
                .iter()
                .any(|n| !n.is_finite() || n.length_squared() < 1e-12)
            {
                mesh.compute_normals();
            } else {
                mesh.normals.iter_mut().for_each(|n| *n = n.normalize());
            }
        }
        None => mesh.compute_normals(),
    }
    Ok(mesh)
}
