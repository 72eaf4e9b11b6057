//! Drawing: the cloud, both search trees (live while they grow), every path
//! stage, start and goal markers and the solid-building layer, each
//! toggleable. Trees and paths are retained gizmo assets, rebuilt only when
//! they change — never re-submitted every frame.

use bevy::prelude::*;

use bto_core::{Point, StageName};

use crate::app::frame::to_bevy;
use crate::app::sets::SimSystems;
use crate::app::sim::cloud::{LoadedCloud, PlanningScene};
use crate::app::sim::editor::StalePlan;
use crate::app::sim::planning::{LiveTrees, PlanState, TreeView};
use crate::app::sim::scenario::ActiveScenario;
use crate::app::view::points::{ColorMode, PointMaterial, choose_level, point_chunks};
use crate::app::view::surroundings::Surroundings;

/// What is shown.
#[derive(Resource, Debug, Clone)]
pub struct Layers {
    pub cloud: bool,
    pub start_tree: bool,
    pub goal_tree: bool,
    pub stages: [bool; 4],
    pub markers: bool,
    pub solid: bool,
    /// A rover's drivable-ground overlay.
    pub ground: bool,
    /// The LiDAR's live returns, the replanned paths, the sensor's field
    /// of view.
    pub returns: bool,
    pub replans: bool,
    pub fov: bool,
    /// Obstacles the map lacks are drawn before the sensor finds them
    /// (else only once a ray has hit them).
    pub unknown_obstacles: bool,
    pub point_size: f32,
    pub color_mode: ColorMode,
}

impl Default for Layers {
    fn default() -> Self {
        Self {
            cloud: true,
            start_tree: true,
            goal_tree: true,
            stages: [true; 4],
            markers: true,
            solid: false,
            ground: true,
            returns: true,
            replans: true,
            fov: false,
            unknown_obstacles: true,
            point_size: 2.0,
            color_mode: ColorMode::Height,
        }
    }
}

/// The paper's colours: start tree blue, goal tree red; raw red,
/// down-sampled yellow, up-sampled green, smoothed blue.
pub fn stage_color(s: StageName) -> Color {
    match s {
        StageName::Raw => Color::srgb(0.9, 0.1, 0.1),
        StageName::Downsampled => Color::srgb(1.0, 0.85, 0.0),
        StageName::Upsampled => Color::srgb(0.0, 0.8, 0.1),
        StageName::Smoothed => Color::srgb(0.1, 0.3, 1.0),
    }
}
pub const START_TREE: Color = Color::srgb(0.35, 0.55, 1.0);
pub const GOAL_TREE: Color = Color::srgb(1.0, 0.4, 0.4);
/// A path planned with older settings.
pub const STALE: Color = Color::srgb(0.45, 0.45, 0.45);

/// One level of detail of one chunk of the cloud.
#[derive(Component, Debug, Clone, Copy)]
pub struct CloudChunk {
    pub level: u8,
    pub levels: u8,
    pub full: u32,
    pub center: Vec3,
    pub radius: f32,
}
#[derive(Component, Clone, Copy, PartialEq, Eq)]
pub enum TreeSide {
    Start,
    Goal,
}

/// One chunk of a drawn tree: the edges of nodes `index·TREE_CHUNK ..
/// (index+1)·TREE_CHUNK`. A growing tree only redraws its last chunk.
#[derive(Component, Clone, Copy)]
pub struct TreeChunk {
    pub side: TreeSide,
    pub index: usize,
}

/// Nodes per drawn tree chunk.
pub const TREE_CHUNK: usize = 2048;
#[derive(Component, Clone, Copy)]
pub struct StageLine(pub StageName);
#[derive(Component, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    Start,
    Goal,
}
#[derive(Component)]
pub struct SolidLayer;

/// What is on screen where the sim's resources cannot say it (their
/// change detection says when the rest must be redrawn).
#[derive(Resource, Default)]
struct Drawn {
    color_mode: ColorMode,
    material: Option<Handle<PointMaterial>>,
}

/// When the first path appeared on screen (for the launch-time figure).
#[derive(Resource, Debug, Clone, Copy)]
pub struct FirstPathShown(pub std::time::Duration);

#[derive(Resource, Debug, Clone, Copy)]
pub struct LaunchInstant(pub std::time::Instant);

pub struct VizPlugin {
    /// Start with the solid-building layer shown.
    pub show_solid: bool,
}

impl Plugin for VizPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(Layers { solid: self.show_solid, ..Layers::default() })
            .init_resource::<Drawn>()
            .insert_resource(LaunchInstant(std::time::Instant::now()))
            .add_systems(Startup, spawn_static)
            .add_systems(
                Update,
                (
                    // Independent of each other;
                    (draw_cloud, draw_trees, draw_stages, draw_solid, place_markers),
                    // the layer switches and the level of detail then see
                    // what they spawned.
                    (apply_layers, choose_cloud_lod).chain(),
                )
                    .chain()
                    .in_set(SimSystems::Present),
            );
    }
}

fn spawn_static(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    mut gizmos: ResMut<Assets<GizmoAsset>>,
) {
    commands.insert_resource(GlobalAmbientLight { brightness: 400.0, ..default() });
    commands.spawn((
        DirectionalLight { illuminance: 4000.0, ..default() },
        Transform::from_xyz(1.0, 3.0, 2.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    let sphere = meshes.add(Sphere::new(1.0));
    for (m, c) in [(Marker::Start, Color::srgb(0.1, 0.2, 1.0)), (Marker::Goal, Color::srgb(1.0, 0.1, 0.1))] {
        commands.spawn((
            m,
            Mesh3d(sphere.clone()),
            MeshMaterial3d(materials.add(StandardMaterial { base_color: c, unlit: true, ..default() })),
            Transform::default(),
            Visibility::Hidden,
        ));
    }
    for s in StageName::ALL {
        let width = if s == StageName::Smoothed { 4.0 } else { 3.0 };
        commands.spawn((
            StageLine(s),
            Gizmo {
                handle: gizmos.add(GizmoAsset::new()),
                line_config: GizmoLineConfig { width, ..default() },
                depth_bias: -0.01,
            },
            Transform::default(),
        ));
    }
}

#[allow(clippy::too_many_arguments)]
fn draw_cloud(
    mut commands: Commands,
    loaded: Res<LoadedCloud>,
    surroundings: Option<Res<Surroundings>>,
    layers: Res<Layers>,
    mut drawn: ResMut<Drawn>,
    old: Query<Entity, With<CloudChunk>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<PointMaterial>>,
) {
    let material = drawn
        .material
        .get_or_insert_with(|| materials.add(PointMaterial { settings: Vec4::new(layers.point_size, 0.0, 0.0, 0.0) }))
        .clone();
    if let Some(mut m) = materials.get_mut(&material)
        && m.settings.x != layers.point_size
    {
        m.settings.x = layers.point_size;
    }
    let around_changed = surroundings.as_ref().is_some_and(|s| s.is_changed());
    if !loaded.is_changed() && !around_changed && drawn.color_mode == layers.color_mode {
        return;
    }
    for e in &old {
        commands.entity(e).despawn();
    }
    drawn.color_mode = layers.color_mode;
    let Some(cloud) = loaded.cloud.as_ref() else { return };
    // The corridor's cloud, and its surroundings when read (one frame).
    let around = surroundings.as_ref().and_then(|s| s.cloud.as_ref()).filter(|a| a.origin == cloud.origin);
    for c in std::iter::once(cloud).chain(around).flat_map(|c| point_chunks(c, layers.color_mode)) {
        let lod = CloudChunk { level: c.level, levels: c.levels, full: c.full, center: c.center, radius: c.radius };
        let vis = if c.level == 0 { Visibility::Inherited } else { Visibility::Hidden };
        commands.spawn((lod, Mesh3d(meshes.add(c.mesh)), MeshMaterial3d(material.clone()), Transform::default(), vis));
    }
}

fn chunk_asset(tree: &TreeView, chunk: usize, color: Color) -> GizmoAsset {
    let mut g = GizmoAsset::new();
    for (a, b) in tree.edges(chunk * TREE_CHUNK, (chunk + 1) * TREE_CHUNK) {
        g.line(to_bevy(&a), to_bevy(&b), color);
    }
    g
}

/// Redraw the tree chunks that changed since the last frame (new nodes go
/// into the last chunk; an RRT* rewiring redraws from its lowest node).
fn draw_trees(
    mut commands: Commands,
    mut trees: ResMut<LiveTrees>,
    chunks: Query<(&TreeChunk, &Gizmo)>,
    mut assets: ResMut<Assets<GizmoAsset>>,
) {
    if !trees.is_changed() {
        return;
    }
    let dirty = std::mem::take(&mut trees.dirty_from);
    for (k, side) in [TreeSide::Start, TreeSide::Goal].into_iter().enumerate() {
        let Some(from) = dirty[k] else { continue };
        let (tree, color) = match side {
            TreeSide::Start => (&trees.start, START_TREE),
            TreeSide::Goal => (&trees.goal, GOAL_TREE),
        };
        let mut have: Vec<Option<&Handle<GizmoAsset>>> = Vec::new();
        for (c, g) in &chunks {
            if c.side == side {
                if have.len() <= c.index {
                    have.resize(c.index + 1, None);
                }
                have[c.index] = Some(&g.handle);
            }
        }
        let needed = tree.len().div_ceil(TREE_CHUNK);
        for c in from / TREE_CHUNK..needed.max(have.len()) {
            let asset = if c < needed { chunk_asset(tree, c, color) } else { GizmoAsset::new() };
            match have.get(c).copied().flatten() {
                Some(h) => {
                    if let Some(mut a) = assets.get_mut(h) {
                        *a = asset;
                    }
                }
                None => {
                    commands.spawn((
                        TreeChunk { side, index: c },
                        side,
                        Gizmo {
                            handle: assets.add(asset),
                            line_config: GizmoLineConfig { width: 1.0, ..default() },
                            ..default()
                        },
                        Transform::default(),
                    ));
                }
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn draw_stages(
    mut commands: Commands,
    plan: Res<PlanState>,
    stale: Res<StalePlan>,
    lines: Query<(&StageLine, &Gizmo)>,
    mut assets: ResMut<Assets<GizmoAsset>>,
    launch: Res<LaunchInstant>,
    shown: Option<Res<FirstPathShown>>,
) {
    if !(plan.is_changed() || stale.is_changed()) {
        return;
    }
    // A plan of older settings is drawn grey (the panel says it is stale).
    let stale_now = stale.0;
    let outcome = plan.outcome.as_ref();
    for (line, gizmo) in &lines {
        let mut g = GizmoAsset::new();
        if let Some(stage) = outcome.and_then(|o| o.result.stage(line.0)) {
            let color = if stale_now { STALE } else { stage_color(line.0) };
            g.linestrip(stage.points.iter().map(to_bevy), color);
        }
        if let Some(mut a) = assets.get_mut(&gizmo.handle) {
            *a = g;
        }
    }
    if shown.is_none() && outcome.is_some_and(|o| o.result.success()) {
        let t = launch.0.elapsed();
        info!("first path on screen {:.2} s after launch", t.as_secs_f64());
        commands.insert_resource(FirstPathShown(t));
    }
}

fn draw_solid(
    mut commands: Commands,
    planning: Res<PlanningScene>,
    old: Query<Entity, With<SolidLayer>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    if !planning.is_changed() {
        return;
    }
    for e in &old {
        commands.entity(e).despawn();
    }
    let Some(scene) = planning.scene.as_ref() else { return };
    let (pos, idx) = scene.world.columns().solid_mesh();
    if idx.is_empty() {
        return;
    }
    let pos: Vec<[f32; 3]> = pos.iter().map(|p| [p[0], p[2], -p[1]]).collect();
    let mut mesh = Mesh::new(bevy::mesh::PrimitiveTopology::TriangleList, bevy::asset::RenderAssetUsages::RENDER_WORLD)
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, pos)
        .with_inserted_indices(bevy::mesh::Indices::U32(idx));
    // Every quad has its own four vertices, so smooth normals are the flat ones.
    mesh.compute_smooth_normals();
    commands.spawn((
        SolidLayer,
        Mesh3d(meshes.add(mesh)),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgba(0.8, 0.25, 0.2, 0.45),
            alpha_mode: AlphaMode::Blend,
            cull_mode: None,
            double_sided: true,
            ..default()
        })),
        Transform::default(),
        Visibility::Hidden,
    ));
}

fn place_markers(
    scenario: Res<ActiveScenario>,
    loaded: Res<LoadedCloud>,
    planning: Res<PlanningScene>,
    mut markers: Query<(&Marker, &mut Transform)>,
) {
    // Only when the scenario, the cloud or the scene changed (the bounds
    // walk the cloud).
    if !(scenario.is_changed() || loaded.is_changed() || planning.is_changed()) {
        return;
    }
    let Some(cloud) = loaded.cloud.as_ref() else { return };
    // Visible from the framed view, never smaller than the safe distance.
    let b = cloud.local_bounds();
    let extent = (b.max[0] - b.min[0]).max(b.max[1] - b.min[1]);
    let radius = planning.scene.as_ref().map_or(1.0, |s| s.safe).max(extent * 0.01) as f32;
    for (m, mut t) in &mut markers {
        let p = match m {
            Marker::Start => scenario.start,
            Marker::Goal => scenario.goal,
        };
        t.translation = to_bevy(&cloud.to_local(&Point::from(p)));
        t.scale = Vec3::splat(radius);
    }
}

#[allow(clippy::type_complexity)]
fn apply_layers(
    layers: Res<Layers>,
    loaded: Res<LoadedCloud>,
    mut q: ParamSet<(
        Query<(&TreeSide, &mut Visibility)>,
        Query<(&StageLine, &mut Visibility)>,
        Query<&mut Visibility, With<Marker>>,
        Query<&mut Visibility, With<SolidLayer>>,
    )>,
) {
    let vis = |on: bool| if on { Visibility::Inherited } else { Visibility::Hidden };
    for (side, mut v) in &mut q.p0() {
        v.set_if_neq(vis(match side {
            TreeSide::Start => layers.start_tree,
            TreeSide::Goal => layers.goal_tree,
        }));
    }
    for (line, mut v) in &mut q.p1() {
        let i = StageName::ALL.iter().position(|s| *s == line.0).unwrap_or(0);
        v.set_if_neq(vis(layers.stages[i]));
    }
    let have_cloud = loaded.cloud.is_some();
    for mut v in &mut q.p2() {
        v.set_if_neq(vis(layers.markers && have_cloud));
    }
    for mut v in &mut q.p3() {
        v.set_if_neq(vis(layers.solid));
    }
}

/// Sprites per pixel a chunk may put on screen before a coarser level is used.
const SPRITES_PER_PIXEL: f32 = 1.0;

/// Level of detail: per chunk, show the finest level that does not
/// overfill its projected area (the cloud layer switch hides them all).
fn choose_cloud_lod(
    layers: Res<Layers>,
    cams: Query<(&GlobalTransform, &Projection, &Camera)>,
    mut chunks: Query<(&CloudChunk, &mut Visibility)>,
) {
    let Some((eye, proj, cam)) = cams.iter().next() else { return };
    let height = cam.logical_viewport_size().map_or(720.0, |s| s.y);
    let fov = match proj {
        Projection::Perspective(p) => p.fov,
        _ => std::f32::consts::FRAC_PI_4,
    };
    let focal_px = height / 2.0 / (fov / 2.0).tan();
    let eye = eye.translation();
    for (c, mut v) in &mut chunks {
        let on = layers.cloud
            && c.level == choose_level(c.full, c.levels, c.center, c.radius, eye, focal_px, SPRITES_PER_PIXEL);
        v.set_if_neq(if on { Visibility::Inherited } else { Visibility::Hidden });
    }
}
