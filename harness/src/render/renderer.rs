//! Off-screen rendering of a [`World`]: one draw call per camera over a static vertex buffer, body
//! transforms in a uniform array, RGB (and, when asked, metric depth and segmentation) read back.

use std::collections::HashMap;

use nalgebra::{Matrix4, Vector3};
use rapier3d::prelude::RigidBodyHandle;

use super::camera::CameraView;
use super::gpu::{Gpu, RenderError};
use super::mesh::{self, Vertex, VERTEX_SIZE};
use crate::sim::convert::pose_from_rapier;
use crate::sim::World;

/// Must match `MAX_BODIES` in shader.wgsl.
const MAX_BODIES: usize = 192;
const CAMERA_UNIFORM_SIZE: u64 = 256;
const RGB_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const BACKGROUND: wgpu::Color = wgpu::Color {
    r: 0.62,
    g: 0.68,
    b: 0.75,
    a: 1.0,
};
/// Light travels down and away from the front cameras; ambient share of the shading.
const LIGHT_DIRECTION: [f64; 3] = [-0.35, 0.25, -1.0];
const AMBIENT: f32 = 0.35;

/// Which images to produce. Depth and segmentation cost an extra pass format and readback, so they
/// are rendered only when asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Outputs {
    pub rgb: bool,
    pub depth: bool,
    pub segmentation: bool,
}

impl Outputs {
    pub const RGB: Outputs = Outputs {
        rgb: true,
        depth: false,
        segmentation: false,
    };
    pub const ALL: Outputs = Outputs {
        rgb: true,
        depth: true,
        segmentation: true,
    };
}

/// One camera's images. RGB is row-major HxWx3 sRGB bytes; depth is metres along the optical axis
/// (`far` where nothing was hit); segmentation is the id of the body seen in each pixel (0 = none).
#[derive(Debug, Clone)]
pub struct Frame {
    pub camera: CameraView,
    pub rgb: Option<Vec<u8>>,
    pub depth: Option<Vec<f32>>,
    pub segmentation: Option<Vec<u32>>,
}

/// A request for one camera at one resolution.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraRequest {
    pub name: String,
    pub width: u32,
    pub height: u32,
}

struct Targets {
    width: u32,
    height: u32,
    rgb: wgpu::Texture,
    depth_buffer: wgpu::Texture,
    linear_depth: wgpu::Texture,
    segmentation: wgpu::Texture,
    readback: [wgpu::Buffer; 3],
    padded_row: u32,
}

pub struct Renderer {
    gpu: Gpu,
    pipeline_rgb: wgpu::RenderPipeline,
    pipeline_all: wgpu::RenderPipeline,
    camera_buffer: wgpu::Buffer,
    camera_bind_group: wgpu::BindGroup,
    bodies_buffer: wgpu::Buffer,
    bodies_bind_group: wgpu::BindGroup,
    vertex_buffer: Option<wgpu::Buffer>,
    vertex_count: u32,
    body_slots: Vec<RigidBodyHandle>,
    labels: Vec<(u32, String)>,
    targets: HashMap<usize, Targets>,
}

/// Cameras rendered in one submission at most (each has its own uniform slot and targets).
const MAX_CAMERAS: usize = 8;

impl Renderer {
    pub fn new(gpu: Gpu) -> Renderer {
        let device = &gpu.device;
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("harness shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let uniform_entry = |dynamic: bool, size: u64| wgpu::BindGroupLayoutEntry {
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
            entries: &[uniform_entry(true, 144)],
        });
        let bodies_size = (MAX_BODIES * 64) as u64;
        let bodies_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("bodies"),
            entries: &[uniform_entry(false, bodies_size)],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("harness"),
            bind_group_layouts: &[Some(&camera_layout), Some(&bodies_layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32, 3 => Uint32, 4 => Uint32];
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: VERTEX_SIZE,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &attributes,
        };
        let pipeline = |entry: &str, targets: &[Option<wgpu::ColorTargetState>]| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(entry),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(vertex_layout.clone())],
                },
                primitive: wgpu::PrimitiveState {
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: wgpu::TextureFormat::Depth32Float,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        let pipeline_rgb = pipeline("fs_rgb", &[target(RGB_FORMAT)]);
        let pipeline_all = pipeline(
            "fs_all",
            &[
                target(RGB_FORMAT),
                target(wgpu::TextureFormat::R32Uint),
                target(wgpu::TextureFormat::R32Uint),
            ],
        );
        let camera_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cameras"),
            size: CAMERA_UNIFORM_SIZE * MAX_CAMERAS as u64,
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
                    size: wgpu::BufferSize::new(144),
                }),
            }],
        });
        let bodies_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("bodies"),
            size: bodies_size,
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
        Renderer {
            gpu,
            pipeline_rgb,
            pipeline_all,
            camera_buffer,
            camera_bind_group,
            bodies_buffer,
            bodies_bind_group,
            vertex_buffer: None,
            vertex_count: 0,
            body_slots: Vec::new(),
            labels: Vec::new(),
            targets: HashMap::new(),
        }
    }

    pub fn adapter(&self) -> &super::gpu::AdapterReport {
        &self.gpu.adapter
    }

    /// Segmentation ids and what they name (robot links and scene bodies).
    pub fn segmentation_labels(&self) -> &[(u32, String)] {
        &self.labels
    }

    /// Uploads the geometry of `world` (call once per episode: shapes do not change within one).
    pub fn load(&mut self, world: &World) -> Result<(), RenderError> {
        let parts = world.render_parts();
        let mut slots: Vec<RigidBodyHandle> = Vec::new();
        let mut vertices: Vec<Vertex> = Vec::new();
        let mut labels: Vec<(u32, String)> = Vec::new();
        for part in &parts {
            let slot = match slots.iter().position(|h| *h == part.body) {
                Some(slot) => slot,
                None => {
                    slots.push(part.body);
                    slots.len() - 1
                }
            };
            if slots.len() > MAX_BODIES {
                return Err(RenderError::Input(format!(
                    "the scene has more than {MAX_BODIES} bodies to render"
                )));
            }
            if !labels.iter().any(|(id, _)| *id == part.segment) {
                labels.push((part.segment, part.label.clone()));
            }
            mesh::tessellate(
                &part.shape,
                &part.local,
                part.color,
                slot as u32,
                part.segment,
                &mut vertices,
            );
        }
        let bytes = mesh::vertex_bytes(&vertices);
        let buffer = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("vertices"),
            size: bytes.len().max(4) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.gpu.queue.write_buffer(&buffer, 0, &bytes);
        self.vertex_buffer = Some(buffer);
        self.vertex_count = vertices.len() as u32;
        self.body_slots = slots;
        labels.sort();
        self.labels = labels;
        Ok(())
    }

    /// Renders the named cameras of `world` at their current poses, in one GPU submission.
    pub fn render(
        &mut self,
        world: &World,
        requests: &[CameraRequest],
        outputs: Outputs,
    ) -> Result<Vec<Frame>, RenderError> {
        if requests.len() > MAX_CAMERAS {
            return Err(RenderError::Input(format!(
                "at most {MAX_CAMERAS} cameras per render"
            )));
        }
        let vertex_buffer = self
            .vertex_buffer
            .as_ref()
            .ok_or_else(|| RenderError::Input("no world loaded".into()))?;
        let mut views = Vec::with_capacity(requests.len());
        for request in requests {
            if request.width == 0
                || request.height == 0
                || request.width > 4096
                || request.height > 4096
            {
                return Err(RenderError::Input(format!(
                    "camera '{}': image size {}x{} is not in 1..=4096",
                    request.name, request.width, request.height
                )));
            }
            let view = world
                .camera_view(&request.name, request.width, request.height)
                .ok_or_else(|| {
                    let known: Vec<&str> = world.cameras.iter().map(|c| c.name.as_str()).collect();
                    RenderError::Input(format!(
                        "no camera '{}' in this scene (cameras: {})",
                        request.name,
                        known.join(", ")
                    ))
                })?;
            views.push(view);
        }
        self.upload_bodies(world);
        let depth_or_seg = outputs.depth || outputs.segmentation;
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        for (slot, view) in views.iter().enumerate() {
            self.upload_camera(slot, view);
            let (width, height) = (view.intrinsics.width, view.intrinsics.height);
            let stale = self
                .targets
                .get(&slot)
                .is_none_or(|t| t.width != width || t.height != height);
            if stale {
                let targets = create_targets(&self.gpu.device, width, height);
                self.targets.insert(slot, targets);
            }
            let t = &self.targets[&slot];
            let rgb_view = t.rgb.create_view(&Default::default());
            let depth_view = t.linear_depth.create_view(&Default::default());
            let seg_view = t.segmentation.create_view(&Default::default());
            let zbuffer = t.depth_buffer.create_view(&Default::default());
            let attachment = |view, clear| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(clear),
                        store: wgpu::StoreOp::Store,
                    },
                })
            };
            let far = wgpu::Color {
                r: (view.far as f32).to_bits() as f64,
                g: 0.0,
                b: 0.0,
                a: 1.0,
            };
            let none = wgpu::Color {
                r: 0.0,
                g: 0.0,
                b: 0.0,
                a: 0.0,
            };
            let mut attachments = vec![attachment(&rgb_view, BACKGROUND)];
            if depth_or_seg {
                attachments.push(attachment(&depth_view, far));
                attachments.push(attachment(&seg_view, none));
            }
            {
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("camera"),
                    color_attachments: &attachments,
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &zbuffer,
                        depth_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(1.0),
                            store: wgpu::StoreOp::Discard,
                        }),
                        stencil_ops: None,
                    }),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(if depth_or_seg {
                    &self.pipeline_all
                } else {
                    &self.pipeline_rgb
                });
                pass.set_bind_group(
                    0,
                    &self.camera_bind_group,
                    &[(slot as u64 * CAMERA_UNIFORM_SIZE) as u32],
                );
                pass.set_bind_group(1, &self.bodies_bind_group, &[]);
                pass.set_vertex_buffer(0, vertex_buffer.slice(..));
                pass.draw(0..self.vertex_count, 0..1);
            }
            let wanted = [outputs.rgb, outputs.depth, outputs.segmentation];
            let textures = [&t.rgb, &t.linear_depth, &t.segmentation];
            for k in 0..3 {
                if wanted[k] {
                    encoder.copy_texture_to_buffer(
                        wgpu::TexelCopyTextureInfo {
                            texture: textures[k],
                            mip_level: 0,
                            origin: wgpu::Origin3d::ZERO,
                            aspect: wgpu::TextureAspect::All,
                        },
                        wgpu::TexelCopyBufferInfo {
                            buffer: &t.readback[k],
                            layout: wgpu::TexelCopyBufferLayout {
                                offset: 0,
                                bytes_per_row: Some(t.padded_row),
                                rows_per_image: Some(height),
                            },
                        },
                        wgpu::Extent3d {
                            width,
                            height,
                            depth_or_array_layers: 1,
                        },
                    );
                }
            }
        }
        self.gpu.queue.submit([encoder.finish()]);
        let wanted = [outputs.rgb, outputs.depth, outputs.segmentation];
        for slot in 0..views.len() {
            for (k, want) in wanted.iter().enumerate() {
                if *want {
                    self.targets[&slot].readback[k]
                        .slice(..)
                        .map_async(wgpu::MapMode::Read, |_| {});
                }
            }
        }
        self.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        let mut frames = Vec::with_capacity(views.len());
        for (slot, view) in views.into_iter().enumerate() {
            let t = &self.targets[&slot];
            let (w, h) = (t.width as usize, t.height as usize);
            let read = |k: usize| -> Result<Vec<u8>, RenderError> {
                let buffer = &t.readback[k];
                let data = buffer
                    .slice(..)
                    .get_mapped_range()
                    .map_err(|e| RenderError::Gpu(e.to_string()))?;
                let mut rows = Vec::with_capacity(w * h * 4);
                for row in 0..h {
                    let start = row * t.padded_row as usize;
                    rows.extend_from_slice(&data[start..start + w * 4]);
                }
                drop(data);
                buffer.unmap();
                Ok(rows)
            };
            let word = |b: &[u8]| [b[0], b[1], b[2], b[3]];
            let rgb = if outputs.rgb {
                Some(
                    read(0)?
                        .chunks_exact(4)
                        .flat_map(|p| [p[0], p[1], p[2]])
                        .collect(),
                )
            } else {
                None
            };
            let depth = if outputs.depth {
                Some(
                    read(1)?
                        .chunks_exact(4)
                        .map(|b| f32::from_le_bytes(word(b)))
                        .collect(),
                )
            } else {
                None
            };
            let segmentation = if outputs.segmentation {
                Some(
                    read(2)?
                        .chunks_exact(4)
                        .map(|b| u32::from_le_bytes(word(b)))
                        .collect(),
                )
            } else {
                None
            };
            frames.push(Frame {
                camera: view,
                rgb,
                depth,
                segmentation,
            });
        }
        Ok(frames)
    }

    fn upload_bodies(&self, world: &World) {
        let mut bytes = Vec::with_capacity(self.body_slots.len() * 64);
        for handle in &self.body_slots {
            let pose = pose_from_rapier(world.physics.bodies[*handle].position());
            push_matrix(&mut bytes, &pose.to_homogeneous());
        }
        self.gpu.queue.write_buffer(&self.bodies_buffer, 0, &bytes);
    }

    fn upload_camera(&self, slot: usize, view: &CameraView) {
        let mut bytes = Vec::with_capacity(144);
        push_matrix(&mut bytes, &(view.projection_matrix() * view.view_matrix()));
        push_matrix(&mut bytes, &view.view_matrix());
        let light = Vector3::from(LIGHT_DIRECTION).normalize();
        for v in [light.x as f32, light.y as f32, light.z as f32, AMBIENT] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        self.gpu.queue.write_buffer(
            &self.camera_buffer,
            slot as u64 * CAMERA_UNIFORM_SIZE,
            &bytes,
        );
    }
}

/// Column-major f32, as WGSL's mat4x4 reads it.
fn push_matrix(bytes: &mut Vec<u8>, m: &Matrix4<f64>) {
    for v in m.iter() {
        bytes.extend_from_slice(&(*v as f32).to_le_bytes());
    }
}

fn create_targets(device: &wgpu::Device, width: u32, height: u32) -> Targets {
    let texture = |format, usage| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: None,
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    };
    let color = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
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
    Targets {
        width,
        height,
        rgb: texture(RGB_FORMAT, color),
        depth_buffer: texture(
            wgpu::TextureFormat::Depth32Float,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        ),
        linear_depth: texture(wgpu::TextureFormat::R32Uint, color),
        segmentation: texture(wgpu::TextureFormat::R32Uint, color),
        readback: [readback(), readback(), readback()],
        padded_row,
    }
}
