// Screen-space point sprites: every cloud point is a triangle of three
// vertices at the same position; the vertex shader pushes each corner out so
// that the triangle's inscribed circle is the point (size in pixels), the
// fragment shader cuts that circle out.

#import bevy_pbr::{
    mesh_functions,
    mesh_view_bindings::view,
    view_transformations::position_world_to_clip,
}

// x: point size in pixels.
@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> settings: vec4<f32>;

struct Vertex {
    @builtin(instance_index) instance_index: u32,
    @location(0) position: vec3<f32>,
    @location(1) corner: vec4<f32>,
    @location(2) color: vec4<f32>,
};

struct VertexOutput {
    @builtin(position) clip_position: vec4<f32>,
    @location(0) color: vec4<f32>,
    @location(1) corner: vec2<f32>,
};

@vertex
fn vertex(v: Vertex) -> VertexOutput {
    let world_from_local = mesh_functions::get_world_from_local(v.instance_index);
    let world = mesh_functions::mesh_position_local_to_world(world_from_local, vec4<f32>(v.position, 1.0));
    var clip = position_world_to_clip(world.xyz);
    let size = settings.x;
    // Corners lie at twice the inscribed radius (size / 2 pixels).
    clip.x += v.corner.x * 2.0 * size / view.viewport.z * clip.w;
    clip.y += v.corner.y * 2.0 * size / view.viewport.w * clip.w;
    var out: VertexOutput;
    out.clip_position = clip;
    out.color = v.color;
    out.corner = v.corner.xy * 2.0;
    return out;
}

@fragment
fn fragment(in: VertexOutput) -> @location(0) vec4<f32> {
    if dot(in.corner, in.corner) > 1.0 {
        discard;
    }
    return in.color;
}
