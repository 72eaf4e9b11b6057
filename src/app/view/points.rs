//! Point rendering that stays interactive with millions of points: chunks
//! of 16 384 points, one mesh each (frustum-culled), drawn as screen-space
//! sprites by a small material. Point size is a uniform (no rebuild); the
//! colour mode rebuilds the colour attribute.

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{MeshVertexAttribute, MeshVertexBufferLayoutRef, PrimitiveTopology, VertexAttributeValues};
use bevy::pbr::{MaterialPipeline, MaterialPipelineKey};
use bevy::prelude::*;
use bevy::render::render_resource::{
    AsBindGroup, RenderPipelineDescriptor, SpecializedMeshPipelineError, VertexFormat,
};
use bevy::shader::ShaderRef;

use bto_core::cloud::PointCloud;

pub const CHUNK: usize = 16_384;

pub const ATTRIBUTE_CORNER: MeshVertexAttribute =
    MeshVertexAttribute::new("PointCorner", 917_340_411, VertexFormat::Snorm8x4);
pub const ATTRIBUTE_POINT_COLOR: MeshVertexAttribute =
    MeshVertexAttribute::new("PointColor", 917_340_412, VertexFormat::Unorm8x4);

/// Screen-space point sprites.
#[derive(Asset, TypePath, AsBindGroup, Debug, Clone)]
pub struct PointMaterial {
    /// x: point size in pixels.
    #[uniform(0)]
    pub settings: Vec4,
}

impl Material for PointMaterial {
    fn vertex_shader() -> ShaderRef {
        "shaders/points.wgsl".into()
    }
    fn fragment_shader() -> ShaderRef {
        "shaders/points.wgsl".into()
    }
    fn enable_prepass() -> bool {
        false
    }
    fn enable_shadows() -> bool {
        false
    }
    fn specialize(
        _pipeline: &MaterialPipeline,
        descriptor: &mut RenderPipelineDescriptor,
        layout: &MeshVertexBufferLayoutRef,
        _key: MaterialPipelineKey<Self>,
    ) -> Result<(), SpecializedMeshPipelineError> {
        let vertex_layout = layout.0.get_layout(&[
            Mesh::ATTRIBUTE_POSITION.at_shader_location(0),
            ATTRIBUTE_CORNER.at_shader_location(1),
            ATTRIBUTE_POINT_COLOR.at_shader_location(2),
        ])?;
        descriptor.vertex.buffers = vec![vertex_layout];
        descriptor.primitive.cull_mode = None;
        Ok(())
    }
}

/// What the cloud is coloured by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColorMode {
    #[default]
    Height,
    Classification,
    Intensity,
    Rgb,
}

impl ColorMode {
    pub const ALL: [ColorMode; 4] =
        [ColorMode::Height, ColorMode::Classification, ColorMode::Intensity, ColorMode::Rgb];
    pub fn label(self) -> &'static str {
        match self {
            ColorMode::Height => "height",
            ColorMode::Classification => "classification",
            ColorMode::Intensity => "intensity",
            ColorMode::Rgb => "RGB",
        }
    }
    /// Whether the cloud has what this mode needs.
    pub fn available(self, cloud: &PointCloud) -> bool {
        match self {
            ColorMode::Height => true,
            ColorMode::Classification => cloud.attributes.classification.is_some(),
            ColorMode::Intensity => cloud.attributes.intensity.is_some(),
            ColorMode::Rgb => cloud.attributes.rgb.is_some(),
        }
    }
}

/// A perceptual-ish height ramp (dark blue → teal → yellow).
fn ramp(t: f32) -> [u8; 4] {
    let t = t.clamp(0.0, 1.0);
    let stops = [[0.15, 0.1, 0.45], [0.1, 0.5, 0.6], [0.35, 0.75, 0.35], [0.98, 0.9, 0.2]];
    let x = t * 3.0;
    let i = (x.floor() as usize).min(2);
    let f = x - i as f32;
    let c = [0, 1, 2].map(|k| stops[i][k] * (1.0 - f) + stops[i + 1][k] * f);
    [(c[0] * 255.0) as u8, (c[1] * 255.0) as u8, (c[2] * 255.0) as u8, 255]
}

/// ASPRS class colours.
pub fn class_color(c: u8) -> [u8; 4] {
    match c {
        2 => [170, 130, 80, 255],       // ground
        3..=5 => [60, 170, 60, 255],    // vegetation
        6 => [200, 70, 60, 255],        // building
        9 => [60, 110, 220, 255],       // water
        17 | 26 => [230, 200, 60, 255], // bridge
        7 | 18 => [255, 0, 255, 255],   // noise
        _ => [150, 150, 150, 255],
    }
}

/// One colour per point; falls back to height when the attribute is missing.
pub fn point_colors(cloud: &PointCloud, mode: ColorMode) -> Vec<[u8; 4]> {
    let a = &cloud.attributes;
    match (mode, &a.classification, &a.intensity, &a.rgb) {
        (ColorMode::Classification, Some(c), _, _) => c.iter().map(|&k| class_color(k)).collect(),
        (ColorMode::Intensity, _, Some(i), _) => {
            let mut sorted: Vec<u16> = i.iter().step_by((i.len() / 10_000).max(1)).copied().collect();
            sorted.sort_unstable();
            let hi = sorted[(sorted.len() * 98 / 100).min(sorted.len() - 1)].max(1) as f32;
            i.iter()
                .map(|&v| {
                    let g = ((v as f32 / hi).min(1.0) * 235.0 + 20.0) as u8;
                    [g, g, g, 255]
                })
                .collect()
        }
        (ColorMode::Rgb, _, _, Some(rgb)) => {
            rgb.iter().map(|c| [(c[0] >> 8) as u8, (c[1] >> 8) as u8, (c[2] >> 8) as u8, 255]).collect()
        }
        _ => {
            let b = cloud.local_bounds();
            let (lo, hi) = (b.min[2] as f32, b.max[2].max(b.min[2] + 1e-3) as f32);
            cloud.points.iter().map(|p| ramp((p[2] - lo) / (hi - lo))).collect()
        }
    }
}

/// One level of detail of one chunk: a random subset of a tile of the cloud.
pub struct PointChunk {
    pub mesh: Mesh,
    /// Chunk id (all levels of one chunk share it).
    pub chunk: u32,
    pub level: u8,
    pub levels: u8,
    /// Points of the full-detail level.
    pub full: u32,
    /// Bounding sphere in Bevy coordinates.
    pub center: Vec3,
    pub radius: f32,
}

/// A cheap deterministic shuffle key.
fn mix(i: u64) -> u64 {
    let mut x = i.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// The cloud as sprite meshes in Bevy coordinates (Y up): spatial tiles of
/// about [`CHUNK`] points, each point a triangle around its inscribed disc,
/// and per chunk coarser levels (¼, 1/16 …) of a random subset, so far-away
/// chunks draw fewer sprites.
pub fn point_chunks(cloud: &PointCloud, mode: ColorMode) -> Vec<PointChunk> {
    let colors = point_colors(cloud, mode);
    let n = cloud.len();
    let b = cloud.local_bounds();
    let area = ((b.max[0] - b.min[0]) * (b.max[1] - b.min[1])).max(1.0);
    let tile = (area * CHUNK as f64 / n.max(1) as f64).sqrt().max(1.0);
    let tiles_x = ((b.max[0] - b.min[0]) / tile).floor() as u64 + 1;
    let key = |i: usize| {
        let p = cloud.points[i];
        let tx = ((p[0] as f64 - b.min[0]) / tile) as u64;
        let ty = ((p[1] as f64 - b.min[1]) / tile) as u64;
        ty * tiles_x + tx
    };
    let mut order: Vec<(u64, u64, u32)> = (0..n).map(|i| (key(i), mix(i as u64), i as u32)).collect();
    order.sort_unstable();
    // Corners of a triangle whose inscribed circle is the sprite (Snorm8:
    // 127 = 1.0; the shader doubles them).
    const CORNERS: [[i8; 4]; 3] = [[0, 127, 0, 0], [-110, -64, 0, 0], [110, -64, 0, 0]];
    let mut out = Vec::new();
    let mut chunk_id = 0u32;
    let mut start = 0;
    while start < order.len() {
        let tile_key = order[start].0;
        let mut end = start;
        while end < order.len() && order[end].0 == tile_key && end - start < CHUNK {
            end += 1;
        }
        let ids: Vec<usize> = order[start..end].iter().map(|o| o.2 as usize).collect();
        let v: Vec<Vec3> = ids
            .iter()
            .map(|&i| {
                let p = cloud.points[i];
                Vec3::new(p[0], p[2], -p[1])
            })
            .collect();
        let (lo, hi) =
            v.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(a, b), p| (a.min(*p), b.max(*p)));
        let (center, radius) = ((lo + hi) / 2.0, ((hi - lo).length() / 2.0).max(0.5));
        let mut counts = vec![ids.len()];
        while *counts.last().expect("non-empty") / 4 >= 256 {
            counts.push(counts.last().expect("non-empty") / 4);
        }
        for (level, &m) in counts.iter().enumerate() {
            let mut pos = Vec::with_capacity(m * 3);
            let mut corner = Vec::with_capacity(m * 3);
            let mut color = Vec::with_capacity(m * 3);
            for k in 0..m {
                for c in CORNERS {
                    pos.push(v[k].to_array());
                    corner.push(c);
                    color.push(colors[ids[k]]);
                }
            }
            let mesh = Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::RENDER_WORLD)
                .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, pos)
                .with_inserted_attribute(ATTRIBUTE_CORNER, VertexAttributeValues::Snorm8x4(corner))
                .with_inserted_attribute(ATTRIBUTE_POINT_COLOR, VertexAttributeValues::Unorm8x4(color));
            out.push(PointChunk {
                mesh,
                chunk: chunk_id,
                level: level as u8,
                levels: counts.len() as u8,
                full: ids.len() as u32,
                center,
                radius,
            });
        }
        chunk_id += 1;
        start = end;
    }
    out
}

/// Which level of a chunk to draw: the finest whose sprites do not exceed
/// `target` per pixel of the chunk's projected disc (`focal_px`: the
/// projection's focal length in pixels).
pub fn choose_level(full: u32, levels: u8, center: Vec3, radius: f32, eye: Vec3, focal_px: f32, target: f32) -> u8 {
    let d = (eye.distance(center) - radius).max(radius * 0.25).max(1e-3);
    let r_px = radius / d * focal_px;
    let area = std::f32::consts::PI * r_px * r_px;
    for k in 0..levels {
        if full as f32 / 4f32.powi(k as i32) <= target * area {
            return k;
        }
    }
    levels - 1
}

pub struct PointsPlugin;

impl Plugin for PointsPlugin {
    fn build(&self, app: &mut App) {
        app.add_plugins(MaterialPlugin::<PointMaterial>::default());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bto_core::cloud::Attributes;

    #[test]
    fn chunks_hold_every_point_once_with_coarser_levels() {
        let n = 3 * CHUNK + 10;
        let pts = (0..n).map(|i| [(i % 300) as f64, (i / 300) as f64, (i % 7) as f64]);
        let cloud = PointCloud::from_file_coords("t", pts, n, Attributes::default()).unwrap();
        let chunks = point_chunks(&cloud, ColorMode::Classification); // falls back to height
        let full: usize = chunks.iter().filter(|c| c.level == 0).map(|c| c.mesh.count_vertices() / 3).sum();
        assert_eq!(full, n, "every point in exactly one full-detail chunk");
        assert!(chunks.iter().all(|c| c.full as usize <= CHUNK));
        for c in chunks.iter().filter(|c| c.level > 0) {
            assert_eq!(c.mesh.count_vertices() / 3, c.full as usize >> (2 * c.level as u32));
        }
        // Spatial tiles: a chunk's bounding sphere is much smaller than the cloud.
        let max_r = chunks.iter().map(|c| c.radius).fold(0.0, f32::max);
        assert!(max_r < 200.0, "{max_r}");
    }

    #[test]
    fn far_chunks_use_coarser_levels() {
        let c = Vec3::ZERO;
        let near = choose_level(16_000, 3, c, 20.0, Vec3::new(0.0, 0.0, 30.0), 600.0, 0.5);
        let far = choose_level(16_000, 3, c, 20.0, Vec3::new(0.0, 0.0, 3000.0), 600.0, 0.5);
        assert_eq!(near, 0);
        assert_eq!(far, 2);
    }

    #[test]
    fn colours_follow_the_mode() {
        let attrs =
            Attributes { classification: Some(vec![2, 6]), intensity: Some(vec![0, 1000]), ..Default::default() };
        let cloud =
            PointCloud::from_file_coords("t", [[0.0, 0.0, 0.0], [1.0, 1.0, 10.0]].into_iter(), 2, attrs).unwrap();
        assert_eq!(point_colors(&cloud, ColorMode::Classification), vec![class_color(2), class_color(6)]);
        let h = point_colors(&cloud, ColorMode::Height);
        assert_ne!(h[0], h[1]);
        let i = point_colors(&cloud, ColorMode::Intensity);
        assert!(i[0][0] < i[1][0]);
    }
}
