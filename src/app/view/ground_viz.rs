//! The rover's drivable ground as an overlay on the terrain (N toggles
//! it): a mesh that follows the ground grid's heights, textured with the
//! colours of `analyze --vehicle rover --plot` (blocked cells by reason,
//! the start's component green, other components pale), shown when the
//! vehicle is a rover.

use bevy::asset::RenderAssetUsages;
use bevy::image::{Image, ImageSampler};
use bevy::prelude::*;
use bevy::render::render_resource::{Extent3d, TextureDimension, TextureFormat};

use bto_core::Point;
use bto_core::vehicle::VehicleKind;
use bto_core::world::GroundGrid;

use crate::app::frame::to_bevy;
use crate::app::sets::SimSystems;
use crate::app::sim::cloud::PlanningScene;
use crate::app::sim::scenario::ActiveScenario;
use crate::app::view::viz::Layers;
use crate::plots::ground_colours;

/// The overlay lies this far above the ground, m.
const LIFT: f64 = 0.06;
/// At most this many mesh quads along a side (the texture keeps every cell).
const QUADS: usize = 256;

#[derive(Component)]
pub struct GroundOverlay;

pub struct GroundOverlayPlugin;

impl Plugin for GroundOverlayPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(Update, (draw_ground, show_ground).chain().in_set(SimSystems::Present));
    }
}

/// One RGBA pixel per cell, row 0 at the grid's origin, `main` the
/// component drawn green.
pub fn ground_texture(g: &GroundGrid, main: u32) -> Vec<u8> {
    let mut data = Vec::with_capacity(g.nx * g.ny * 4);
    for c in 0..g.nx * g.ny {
        let [r, gr, b] = ground_colours::cell(g, c, main);
        data.extend_from_slice(&[r, gr, b, 175]);
    }
    data
}

/// A grid mesh over the ground (local frame → Bevy), at most [`QUADS`]
/// quads a side, with texture coordinates over the whole grid.
pub fn ground_mesh(g: &GroundGrid) -> Mesh {
    let k = g.nx.max(g.ny).div_ceil(QUADS).max(1);
    let xs: Vec<usize> = (0..g.nx).step_by(k).chain(std::iter::once(g.nx)).collect();
    let ys: Vec<usize> = (0..g.ny).step_by(k).chain(std::iter::once(g.ny)).collect();
    let (mut pos, mut uv) = (Vec::new(), Vec::new());
    for &j in &ys {
        for &i in &xs {
            let (x, y) = (g.origin[0] + i as f64 * g.cell, g.origin[1] + j as f64 * g.cell);
            pos.push(to_bevy(&Point::new(x, y, g.ground_at(x, y) + LIFT)).to_array());
            uv.push([i as f32 / g.nx as f32, j as f32 / g.ny as f32]);
        }
    }
    let w = xs.len() as u32;
    let mut idx = Vec::new();
    for j in 0..ys.len() as u32 - 1 {
        for i in 0..w - 1 {
            let a = j * w + i;
            idx.extend_from_slice(&[a, a + 1, a + w + 1, a, a + w + 1, a + w]);
        }
    }
    let normals = vec![[0.0, 1.0, 0.0]; pos.len()];
    Mesh::new(bevy::mesh::PrimitiveTopology::TriangleList, RenderAssetUsages::RENDER_WORLD)
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, pos)
        .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, normals)
        .with_inserted_attribute(Mesh::ATTRIBUTE_UV_0, uv)
        .with_inserted_indices(bevy::mesh::Indices::U32(idx))
}

/// Where the overlay's mesh, material and texture go.
type OverlayAssets<'w> = (ResMut<'w, Assets<Mesh>>, ResMut<'w, Assets<StandardMaterial>>, ResMut<'w, Assets<Image>>);

fn draw_ground(
    mut commands: Commands,
    planning: Res<PlanningScene>,
    scenario: Res<ActiveScenario>,
    old: Query<Entity, With<GroundOverlay>>,
    (mut meshes, mut materials, mut images): OverlayAssets,
    mut main_drawn: Local<Option<u32>>,
) {
    // The start picks the main component: repaint when it moves to another.
    if !planning.is_changed() && !scenario.is_changed() {
        return;
    }
    let (Some(Ok(g)), Some(cloud)) = (&planning.ground, &planning.cloud) else {
        for e in &old {
            commands.entity(e).despawn();
        }
        return;
    };
    let start = cloud.to_local(&scenario.start_point());
    let main = ground_colours::main_component(g, Some(&start));
    let existing = old.iter().next();
    if !planning.is_changed()
        && let Some(e) = existing
    {
        // Only the scenario changed: repaint in place if the start moved
        // to another component (most edits change nothing here).
        if *main_drawn != Some(main) {
            commands.entity(e).insert(GroundTextureData(ground_texture(g, main)));
            *main_drawn = Some(main);
        }
        return;
    }
    *main_drawn = Some(main);
    let data = ground_texture(g, main);
    for e in &old {
        commands.entity(e).despawn();
    }
    let size = Extent3d { width: g.nx as u32, height: g.ny as u32, depth_or_array_layers: 1 };
    let mut image =
        Image::new(size, TextureDimension::D2, data, TextureFormat::Rgba8UnormSrgb, RenderAssetUsages::RENDER_WORLD);
    image.sampler = ImageSampler::nearest();
    let texture = images.add(image);
    commands.spawn((
        GroundOverlay,
        Mesh3d(meshes.add(ground_mesh(g))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color_texture: Some(texture),
            unlit: true,
            alpha_mode: AlphaMode::Blend,
            cull_mode: None,
            double_sided: true,
            ..default()
        })),
        Transform::default(),
        Visibility::Hidden,
    ));
}

/// New texture data for the overlay's image (applied by [`show_ground`]).
#[derive(Component)]
struct GroundTextureData(Vec<u8>);

#[allow(clippy::type_complexity)]
fn show_ground(
    mut commands: Commands,
    layers: Res<Layers>,
    scenario: Res<ActiveScenario>,
    mut q: Query<
        (Entity, &mut Visibility, &MeshMaterial3d<StandardMaterial>, Option<&GroundTextureData>),
        With<GroundOverlay>,
    >,
    materials: Res<Assets<StandardMaterial>>,
    mut images: ResMut<Assets<Image>>,
) {
    let on = layers.ground && scenario.vehicle.kind == VehicleKind::Rover;
    for (e, mut v, material, repaint) in &mut q {
        v.set_if_neq(if on { Visibility::Inherited } else { Visibility::Hidden });
        if let Some(GroundTextureData(data)) = repaint {
            let texture = materials.get(&material.0).and_then(|m| m.base_color_texture.clone());
            if let Some(mut image) = texture.and_then(|t| images.get_mut(&t)) {
                image.data = Some(data.clone());
            }
            commands.entity(e).remove::<GroundTextureData>();
        }
    }
}
