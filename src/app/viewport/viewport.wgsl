// Shaders of the 3D viewport (see `mod.rs` for the conventions): world frame right-handed,
// X the person's front, Y the person's left, Z up, centimetres; clip depth 0..1.
//
// The scene is drawn into the viewport's own colour + depth target (`vs_voxel`, `vs_line`),
// then `vs_blit`/`fs_blit*` copy that target into egui's render pass.

struct SceneUniform {
    clip_from_world: mat4x4<f32>,
    // xyz: camera position.
    eye_cm: vec4<f32>,
    // xyz: world position of voxel (0,0,0)'s min corner; w: voxel edge length.
    origin_cm: vec4<f32>,
};

@group(0) @binding(0) var<uniform> scene: SceneUniform;

// A fixed light from the front-left and above, so the top, front and left faces are the
// brightest and every face direction gets its own shade (the shape reads without outlines).
const LIGHT_IN_WORLD: vec3<f32> = vec3<f32>(0.32, 0.48, 0.82);
// Share of the colour that faces away from the light still get.
const AMBIENT: f32 = 0.3;

struct ColourOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) colour: vec4<f32>,
};

// One instance per voxel, 18 vertices: the three faces that look towards the eye (a cube
// never shows more), two triangles each. `faces` has bit 2*axis for the face on the -axis
// side and bit 2*axis+1 for the +axis side; a face whose bit is clear (a neighbour covers it)
// is collapsed outside the depth range so the rasteriser drops it.
@vertex
fn vs_voxel(
    @builtin(vertex_index) vertex: u32,
    @location(0) ijk: vec3<u32>,
    @location(1) rgba: u32,
    @location(2) faces: u32,
) -> ColourOut {
    var out: ColourOut;
    let axis = vertex / 6u;
    let corner = vertex % 6u;
    let size = scene.origin_cm.w;
    let min_cm = scene.origin_cm.xyz + vec3<f32>(ijk) * size;
    var toward_eye = scene.eye_cm.xyz - (min_cm + vec3<f32>(0.5 * size));
    let positive = toward_eye[axis] >= 0.0;
    let bit = 2u * axis + select(0u, 1u, positive);
    if (faces & (1u << bit)) == 0u {
        out.clip = vec4<f32>(0.0, 0.0, 2.0, 1.0);
        out.colour = vec4<f32>(0.0);
        return out;
    }
    // Quad corners in the face plane: (0,0) (1,0) (1,1) | (0,0) (1,1) (0,1).
    let u = select(0.0, 1.0, corner == 1u || corner == 2u || corner == 4u);
    let v = select(0.0, 1.0, corner == 2u || corner == 4u || corner == 5u);
    var local = vec3<f32>(0.0);
    local[axis] = select(0.0, 1.0, positive);
    local[(axis + 1u) % 3u] = u;
    local[(axis + 2u) % 3u] = v;
    var normal = vec3<f32>(0.0);
    normal[axis] = select(-1.0, 1.0, positive);

    let lambert = 0.5 + 0.5 * dot(normal, normalize(LIGHT_IN_WORLD));
    let shade = AMBIENT + (1.0 - AMBIENT) * lambert;
    let colour = unpack4x8unorm(rgba);
    out.clip = scene.clip_from_world * vec4<f32>(min_cm + local * size, 1.0);
    out.colour = vec4<f32>(colour.rgb * shade, colour.a);
    return out;
}

@vertex
fn vs_line(@location(0) position_cm: vec3<f32>, @location(1) rgba: u32) -> ColourOut {
    var out: ColourOut;
    out.clip = scene.clip_from_world * vec4<f32>(position_cm, 1.0);
    out.colour = unpack4x8unorm(rgba);
    return out;
}

@fragment
fn fs_colour(in: ColourOut) -> @location(0) vec4<f32> {
    return in.colour;
}

// ---- Blit of the scene target into egui's pass (its own bind group layout; bindings 1, 2
// so they never collide with the scene's binding 0 in this module).

struct BlitUniform {
    // xy: the scene target's top-left corner in egui's framebuffer, physical px.
    origin_px: vec4<f32>,
};

@group(0) @binding(1) var frame: texture_2d<f32>;
@group(0) @binding(2) var<uniform> blit: BlitUniform;

// One triangle that covers the whole viewport egui set for the callback.
@vertex
fn vs_blit(@builtin(vertex_index) vertex: u32) -> @builtin(position) vec4<f32> {
    let x = f32(i32(vertex & 1u) * 4 - 1);
    let y = f32(i32(vertex >> 1u) * 4 - 1);
    return vec4<f32>(x, y, 0.0, 1.0);
}

fn scene_texel(frag_px: vec2<f32>) -> vec3<f32> {
    let dims = vec2<i32>(textureDimensions(frame));
    let texel = clamp(vec2<i32>(floor(frag_px - blit.origin_px.xy)), vec2<i32>(0), dims - 1);
    return textureLoad(frame, texel, 0).rgb;
}

// The scene target holds gamma-encoded colours, as egui does: copied as they are into a
// non-sRGB framebuffer...
@fragment
fn fs_blit(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    return vec4<f32>(scene_texel(frag.xy), 1.0);
}

// ...and decoded first into an sRGB one (the hardware encodes them again).
@fragment
fn fs_blit_linear(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let c = scene_texel(frag.xy);
    let low = c / 12.92;
    let high = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return vec4<f32>(select(high, low, c <= vec3<f32>(0.04045)), 1.0);
}
