//! GPU state that lives as long as the renderer: shader, pipelines, bind groups, uniform buffers.

use super::mesh::VERTEX_SIZE;

/// Must match `MAX_BODIES` in shader.wgsl.
pub const MAX_BODIES: usize = 192;
/// Cameras rendered in one submission at most; one more uniform slot holds the light's view.
pub const MAX_CAMERAS: usize = 8;
pub const CAMERA_UNIFORM_SIZE: u64 = 256;
/// Bytes of the `Camera` struct in shader.wgsl.
pub const CAMERA_STRUCT_SIZE: u64 = 256;
/// Plain unorm, not `Rgba8UnormSrgb`: the fragment shader encodes sRGB itself (`srgb_encode`).
/// llvmpipe and lavapipe encode an sRGB target with a fast reciprocal square root, whose last
/// bits differ between CPU models (and under qemu), so nearly every RGB image depended on the
/// CPU; the shader's encode uses only exactly rounded operations (README, Hardening: what still
/// follows the CPU, and Mesa's switch for that). With `--msaa` the samples are averaged encoded,
/// not linear.
pub const RGB_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
pub const ZBUFFER_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Texels per side of the shadow map. Over the about 1 m the casters span (`shadow`'s fit), a
/// texel is about 4 mm: finer than a 128 px front camera's pixel on the table (about 8 mm). A
/// larger map costs fill on a software rasteriser (384: 11% fewer front renders/s at the default).
pub const SHADOW_MAP_SIZE: u32 = 256;

pub struct Pipelines {
    pub rgb: wgpu::RenderPipeline,
    pub aux: wgpu::RenderPipeline,
    pub shadow: wgpu::RenderPipeline,
    pub camera_buffer: wgpu::Buffer,
    pub camera_bind_group: wgpu::BindGroup,
    pub bodies_buffer: wgpu::Buffer,
    pub bodies_bind_group: wgpu::BindGroup,
    pub shadow_map: wgpu::Texture,
    pub shadow_bind_group: wgpu::BindGroup,
    /// Binds a 1x1 map instead, for the shadow pass itself (a texture cannot be read and written in
    /// one pass).
    pub no_shadow_bind_group: wgpu::BindGroup,
}

impl Pipelines {
    pub fn new(
        device: &wgpu::Device,
        msaa_samples: u32,
        shadows: bool,
        materials: bool,
    ) -> Pipelines {
        let [camera_layout, bodies_layout, shadow_layout] = bind_group_layouts(device);
        let (rgb, aux, shadow) = render_pipelines(
            device,
            &[&camera_layout, &bodies_layout, &shadow_layout],
            msaa_samples,
            &[
                ("MATERIALS", f64::from(u8::from(materials))),
                ("SHADOWS", f64::from(u8::from(shadows))),
            ],
        );
        let camera_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cameras"),
            size: CAMERA_UNIFORM_SIZE * (MAX_CAMERAS as u64 + 1),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let camera_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("cameras"),
            layout: &camera_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &camera_buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(CAMERA_STRUCT_SIZE),
                }),
            }],
        });
        let bodies_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("bodies"),
            size: BODIES_SIZE,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bodies_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("bodies"),
            layout: &bodies_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: bodies_buffer.as_entire_binding(),
            }],
        });
        let (shadow_map, shadow_bind_group, no_shadow_bind_group) =
            shadow_bind_groups(device, &shadow_layout, shadows);
        Pipelines {
            rgb,
            aux,
            shadow,
            camera_buffer,
            camera_bind_group,
            bodies_buffer,
            bodies_bind_group,
            shadow_map,
            shadow_bind_group,
            no_shadow_bind_group,
        }
    }
}

/// The size of the bodies' uniform array (one 4x4 f32 matrix each).
const BODIES_SIZE: u64 = (MAX_BODIES * 64) as u64;

/// The bind group layouts: cameras (a dynamic uniform), bodies (a uniform array), the shadow map
/// and its comparison sampler.
fn bind_group_layouts(device: &wgpu::Device) -> [wgpu::BindGroupLayout; 3] {
    let uniform = |dynamic: bool, size: u64| wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: dynamic,
            min_binding_size: wgpu::BufferSize::new(size),
        },
        count: None,
    };
    let camera_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("camera"),
        entries: &[uniform(true, CAMERA_STRUCT_SIZE)],
    });
    let bodies_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("bodies"),
        entries: &[uniform(false, BODIES_SIZE)],
    });
    let shadow_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("shadow"),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Depth,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                count: None,
            },
        ],
    });
    [camera_layout, bodies_layout, shadow_layout]
}

/// The three render pipelines over one shader: RGB (multisampled as asked, its look fixed by the
/// shader's override `constants`), depth with segmentation, and the shadow map (depth only,
/// slope-biased).
fn render_pipelines(
    device: &wgpu::Device,
    layouts: &[&wgpu::BindGroupLayout; 3],
    msaa_samples: u32,
    constants: &[(&str, f64)],
) -> (
    wgpu::RenderPipeline,
    wgpu::RenderPipeline,
    wgpu::RenderPipeline,
) {
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("harness shader"),
        source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
    });
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("harness"),
        bind_group_layouts: &[Some(layouts[0]), Some(layouts[1]), Some(layouts[2])],
        immediate_size: 0,
    });
    let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32, 3 => Uint32, 4 => Uint32, 5 => Uint32];
    let vertex_layout = [Some(wgpu::VertexBufferLayout {
        array_stride: VERTEX_SIZE,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &attributes,
    })];
    let depth = |bias| {
        Some(wgpu::DepthStencilState {
            format: ZBUFFER_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias,
        })
    };
    let target = |format| {
        Some(wgpu::ColorTargetState {
            format,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        })
    };
    let pipeline = |label: &str,
                    fragment: Option<(&str, &[Option<wgpu::ColorTargetState>])>,
                    samples: u32,
                    bias| {
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(label),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &vertex_layout,
            },
            primitive: wgpu::PrimitiveState {
                // Every closed primitive is wound counter-clockwise seen from outside (`mesh`).
                cull_mode: Some(wgpu::Face::Back),
                ..Default::default()
            },
            depth_stencil: depth(bias),
            multisample: wgpu::MultisampleState {
                count: samples,
                ..Default::default()
            },
            fragment: fragment.map(|(entry, targets)| wgpu::FragmentState {
                module: &shader,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants,
                    ..Default::default()
                },
                targets,
            }),
            multiview_mask: None,
            cache: None,
        })
    };
    let rgb = pipeline(
        "rgb",
        Some(("fs_rgb", &[target(RGB_FORMAT)])),
        msaa_samples,
        Default::default(),
    );
    let aux = pipeline(
        "depth and segmentation",
        Some((
            "fs_aux",
            &[
                target(wgpu::TextureFormat::R32Uint),
                target(wgpu::TextureFormat::R32Uint),
            ],
        )),
        1,
        Default::default(),
    );
    let slope_bias = wgpu::DepthBiasState {
        constant: 2,
        slope_scale: 2.0,
        clamp: 0.0,
    };
    let shadow = pipeline("shadow map", None, 1, slope_bias);

    (rgb, aux, shadow)
}

/// The shadow map (1x1 without shadows: the shader's shadow strength is then 0 and it is never
/// sampled into light), its bind group, and the bind group of a 1x1 map for passes without
/// shadows.
fn shadow_bind_groups(
    device: &wgpu::Device,
    shadow_layout: &wgpu::BindGroupLayout,
    shadows: bool,
) -> (wgpu::Texture, wgpu::BindGroup, wgpu::BindGroup) {
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("shadow"),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        compare: Some(wgpu::CompareFunction::LessEqual),
        ..Default::default()
    });
    let map = |size: u32| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some("shadow map"),
            size: wgpu::Extent3d {
                width: size,
                height: size,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: ZBUFFER_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
    };
    let bind = |texture: &wgpu::Texture| {
        let view = texture.create_view(&Default::default());
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow"),
            layout: &shadow_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&sampler),
                },
            ],
        })
    };
    // Without shadows the shader's shadow strength is 0 and the map is never sampled into light.
    let shadow_map = map(if shadows { SHADOW_MAP_SIZE } else { 1 });
    let shadow_bind_group = bind(&shadow_map);
    let no_shadow_bind_group = bind(&map(1));
    (shadow_map, shadow_bind_group, no_shadow_bind_group)
}

/// Per-camera render targets and readback buffers at one resolution.
pub struct Targets {
    pub width: u32,
    pub height: u32,
    pub rgb: wgpu::Texture,
    /// The multisampled colour target, resolved into `rgb` (MSAA only).
    pub rgb_msaa: Option<wgpu::Texture>,
    pub zbuffer: wgpu::Texture,
    /// Single-sample z-buffer for the depth and segmentation pass when the RGB pass is multisampled.
    pub aux_zbuffer: Option<wgpu::Texture>,
    pub depth: wgpu::Texture,
    pub segmentation: wgpu::Texture,
    pub readback: [wgpu::Buffer; 3],
    pub padded_row: u32,
}

impl Targets {
    pub fn new(device: &wgpu::Device, width: u32, height: u32, msaa_samples: u32) -> Targets {
        let texture = |format, usage, samples| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: None,
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let color = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let attachment = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let padded_row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = || {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: (padded_row * height) as u64,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let msaa = msaa_samples > 1;
        Targets {
            width,
            height,
            rgb: texture(RGB_FORMAT, color, 1),
            rgb_msaa: msaa.then(|| texture(RGB_FORMAT, attachment, msaa_samples)),
            zbuffer: texture(ZBUFFER_FORMAT, attachment, msaa_samples),
            aux_zbuffer: msaa.then(|| texture(ZBUFFER_FORMAT, attachment, 1)),
            depth: texture(wgpu::TextureFormat::R32Uint, color, 1),
            segmentation: texture(wgpu::TextureFormat::R32Uint, color, 1),
            readback: [readback(), readback(), readback()],
            padded_row,
        }
    }
}
