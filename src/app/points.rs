//! Point rendering that stays interactive with millions of points: chunks
//! of 16 384 points, one mesh each (frustum-culled), drawn as screen-space
//! sprites by a small material. Point size is a uniform (no rebuild); the
//! colour mode rebuilds the colour attribute.

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{Indices, MeshVertexAttribute, MeshVertexBufferLayoutRef, PrimitiveTopology, VertexAttributeValues};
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

/// The cloud as sprite meshes, in Bevy coordinates (Y up).
pub fn point_meshes(cloud: &PointCloud, mode: ColorMode) -> Vec<Mesh> {
    let colors = point_colors(cloud, mode);
    const CORNERS: [[i8; 4]; 4] = [[-127, -127, 0, 0], [127, -127, 0, 0], [127, 127, 0, 0], [-127, 127, 0, 0]];
    cloud
        .points
        .chunks(CHUNK)
        .zip(colors.chunks(CHUNK))
        .map(|(pts, cols)| {
            let n = pts.len();
            let mut pos = Vec::with_capacity(n * 4);
            let mut corner = Vec::with_capacity(n * 4);
            let mut color = Vec::with_capacity(n * 4);
            let mut idx: Vec<u16> = Vec::with_capacity(n * 6);
            for (i, (p, c)) in pts.iter().zip(cols).enumerate() {
                let v = [p[0], p[2], -p[1]];
                for k in CORNERS {
                    pos.push(v);
                    corner.push(k);
                    color.push(*c);
                }
                let b = (i * 4) as u16;
                idx.extend_from_slice(&[b, b + 1, b + 2, b, b + 2, b + 3]);
            }
            Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::RENDER_WORLD)
                .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, pos)
                .with_inserted_attribute(ATTRIBUTE_CORNER, VertexAttributeValues::Snorm8x4(corner))
                .with_inserted_attribute(ATTRIBUTE_POINT_COLOR, VertexAttributeValues::Unorm8x4(color))
                .with_inserted_indices(Indices::U16(idx))
        })
        .collect()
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
    fn meshes_are_chunked_with_four_vertices_per_point() {
        let n = CHUNK + 10;
        let pts = (0..n).map(|i| [i as f64, 0.0, (i % 7) as f64]);
        let cloud = PointCloud::from_file_coords("t", pts, n, Attributes::default()).unwrap();
        let meshes = point_meshes(&cloud, ColorMode::Classification); // falls back to height
        assert_eq!(meshes.len(), 2);
        assert_eq!(meshes[0].count_vertices(), CHUNK * 4);
        assert_eq!(meshes[1].count_vertices(), 40);
        assert_eq!(meshes[1].indices().unwrap().len(), 60);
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
