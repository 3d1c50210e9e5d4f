//! Off-screen rendering of a [`World`]: one draw call per pass over a static vertex buffer, body
//! transforms in a uniform array; RGB and, only when asked, metric depth and segmentation read back.

use std::collections::HashMap;

use nalgebra::{Isometry3, Matrix4, Point3, Vector3};
use rapier3d::prelude::RigidBodyHandle;

use super::appearance::RenderOptions;
use super::camera::CameraView;
use super::gpu::{Gpu, RenderError};
use super::mesh::{self, Vertex};
use super::pipelines::{
    Pipelines, Targets, CAMERA_UNIFORM_SIZE, MAX_BODIES, MAX_CAMERAS, SHADOW_MAP_SIZE,
};
use super::shadow::ShadowFrustum;
use crate::sim::convert::pose_from_rapier;
use crate::sim::World;

/// The sky behind the scene, sRGB-encoded: the colour target holds encoded values (see
/// `pipelines::RGB_FORMAT`), so the clear is linear (0.62, 0.68, 0.75) encoded, which is what
/// the sRGB target stored before: bytes 206, 215, 225.
const BACKGROUND: wgpu::Color = wgpu::Color {
    r: 206.0 / 255.0,
    g: 215.0 / 255.0,
    b: 225.0 / 255.0,
    a: 1.0,
};
/// Ambient share of the shading (the scene's `light` gives direction, intensity and colour).
const AMBIENT: f32 = 0.35;
/// How dark a shadowed surface gets (share of the directional light removed).
const SHADOW_STRENGTH: f32 = 0.6;

/// Which images to produce; depth and segmentation are a second pass, rendered only when asked for.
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

/// The loaded scene's triangles: its distinct vertices and three indices per triangle.
#[derive(Clone)]
struct SceneBuffers {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
}

pub struct Renderer {
    gpu: Gpu,
    options: RenderOptions,
    pipelines: Pipelines,
    geometry: Option<SceneBuffers>,
    /// Corners (three per triangle, each an index) a camera pass draws.
    corner_count: u32,
    /// With shadows, the vertices that cast them, between the scene's that do not (the table) and
    /// the decor's (the room and the table's legs): what only receives shadows is left out of the
    /// shadow pass, which saves most of its fill on a software rasteriser.
    shadow_casters: std::ops::Range<u32>,
    /// What each body slot's transform follows: a rigid body, or a mark cell drawn on one (its
    /// transform collapses to nothing once the cell is removed); `None` is the decor's slot,
    /// placed in the world already.
    body_slots: Vec<Option<(RigidBodyHandle, Option<(usize, usize)>)>>,
    labels: Vec<(u32, String)>,
    /// With shadows, the light's view of the loaded scene.
    shadow_frustum: Option<ShadowFrustum>,
    /// The light's view-projection of the frame being rendered (fitted by `shadow_frustum`).
    light_view_proj: Matrix4<f64>,
    light: tasks::Light,
    targets: HashMap<usize, Targets>,
}

impl Renderer {
    pub fn new(gpu: Gpu) -> Renderer {
        Renderer::with_options(gpu, RenderOptions::default())
    }

    pub fn with_options(gpu: Gpu, options: RenderOptions) -> Renderer {
        let pipelines = Pipelines::new(
            &gpu.device,
            msaa_samples(options),
            options.shadows,
            options.appearance.materials(),
        );
        Renderer {
            gpu,
            options,
            pipelines,
            geometry: None,
            corner_count: 0,
            shadow_casters: 0..0,
            body_slots: Vec::new(),
            labels: Vec::new(),
            shadow_frustum: None,
            light_view_proj: Matrix4::identity(),
            light: tasks::Light::default(),
            targets: HashMap::new(),
        }
    }

    pub fn adapter(&self) -> &super::gpu::AdapterReport {
        &self.gpu.adapter
    }

    pub fn options(&self) -> RenderOptions {
        self.options
    }

    /// Segmentation ids and what they name (robot links and scene bodies).
    pub fn segmentation_labels(&self) -> &[(u32, String)] {
        &self.labels
    }

    /// Uploads the geometry of `world` (once per episode: shapes do not change within one).
    pub fn load(&mut self, world: &World) -> Result<(), RenderError> {
        let mut slots: Vec<Option<(RigidBodyHandle, Option<(usize, usize)>)>> = Vec::new();
        let mut vertices: Vec<Vertex> = Vec::new();
        let mut labels: Vec<(u32, String)> = Vec::new();
        let mut parts = world.render_parts();
        if self.options.shadows {
            // Stable: the casters keep their order, after the parts that cast no shadow. Without
            // a shadow pass the order stays the scene's, so those images are the same as before.
            parts.sort_by_key(|part| part.casts_shadow);
        }
        let mut first_caster = None;
        for part in &parts {
            if part.casts_shadow && first_caster.is_none() {
                first_caster = Some(vertices.len() as u32);
            }
            let key = Some((part.body, part.mark));
            let slot = match slots.iter().position(|s| *s == key) {
                Some(slot) => slot,
                None => {
                    slots.push(key);
                    slots.len() - 1
                }
            };
            if slots.len() > MAX_BODIES {
                return Err(RenderError::Input(format!(
                    "the scene has more than {MAX_BODIES} bodies and mark cells to render"
                )));
            }
            if !labels.iter().any(|(id, _)| *id == part.segment) {
                labels.push((part.segment, part.label.clone()));
            }
            mesh::tessellate(
                &part.shape,
                &part.local,
                part.color,
                part.material,
                slot as u32,
                part.segment,
                &mut vertices,
            );
        }
        let shadow_casters = first_caster.unwrap_or(vertices.len() as u32)..vertices.len() as u32;
        let decor = world.decor_parts();
        if self.options.appearance.materials() && !decor.is_empty() {
            if slots.len() >= MAX_BODIES {
                return Err(RenderError::Input(format!(
                    "the scene has more than {MAX_BODIES} bodies and mark cells to render"
                )));
            }
            slots.push(None);
            for part in decor {
                mesh::tessellate(
                    &part.shape,
                    &part.pose,
                    part.color,
                    part.material,
                    (slots.len() - 1) as u32,
                    0,
                    &mut vertices,
                );
            }
        }
        tracing::debug!(
            triangles = vertices.len() / 3,
            shadow_casting = shadow_casters.len() / 3,
            slots = slots.len(),
            "scene tessellated for rendering"
        );
        // Indices number the corners as `vertices` does, so the caster range holds for both.
        let (distinct, indices) = mesh::indexed(&vertices);
        tracing::debug!(
            corners = indices.len(),
            distinct_vertices = distinct.len(),
            "vertices shared between triangles"
        );
        let buffer = |label, bytes: &[u8], usage| {
            let buffer = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes.len().max(4) as u64,
                usage: usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            self.gpu.queue.write_buffer(&buffer, 0, bytes);
            buffer
        };
        let index_bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        self.geometry = Some(SceneBuffers {
            vertices: buffer(
                "vertices",
                &mesh::vertex_bytes(&distinct),
                wgpu::BufferUsages::VERTEX,
            ),
            indices: buffer("indices", &index_bytes, wgpu::BufferUsages::INDEX),
        });
        self.corner_count = vertices.len() as u32;
        self.shadow_casters = shadow_casters.clone();
        self.body_slots = slots;
        labels.sort();
        self.labels = labels;
        self.light = world.light;
        self.shadow_frustum = self.options.shadows.then(|| {
            ShadowFrustum::new(
                scene_centre(world, &parts),
                Vector3::from(world.light.direction),
                &vertices[shadow_casters.start as usize..shadow_casters.end as usize],
                SHADOW_MAP_SIZE,
            )
        });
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
        let geometry = self
            .geometry
            .clone()
            .ok_or_else(|| RenderError::Input("no world loaded".into()))?;
        let views = camera_views(world, requests, self.options.appearance)?;
        let poses = self.slot_poses(world);
        self.upload_bodies(&poses);
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        if let Some(frustum) = &self.shadow_frustum {
            self.light_view_proj = frustum.view_projection(&poses);
        }
        if self.options.shadows && outputs.rgb {
            self.upload_uniform(MAX_CAMERAS, &self.light_view_proj, &Matrix4::identity());
            self.shadow_pass(&mut encoder, &geometry);
        }
        for (slot, view) in views.iter().enumerate() {
            self.encode_camera(&mut encoder, slot, view, outputs, &geometry);
        }
        self.gpu.queue.submit([encoder.finish()]);
        let wanted = [outputs.rgb, outputs.depth, outputs.segmentation];
        for slot in 0..views.len() {
            for k in (0..3).filter(|&k| wanted[k]) {
                self.targets[&slot].readback[k]
                    .slice(..)
                    .map_async(wgpu::MapMode::Read, |_| {});
            }
        }
        self.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        self.read_frames(views, outputs)
    }

    /// Records `view`'s passes (RGB, then depth and segmentation) and their copies to the
    /// read-back buffers of target `slot`.
    fn encode_camera(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        slot: usize,
        view: &CameraView,
        outputs: Outputs,
        geometry: &SceneBuffers,
    ) {
        let samples = msaa_samples(self.options);
        self.upload_uniform(
            slot,
            &(view.projection_matrix() * view.view_matrix()),
            &view.view_matrix(),
        );
        let (width, height) = (view.intrinsics.width, view.intrinsics.height);
        if self
            .targets
            .get(&slot)
            .is_none_or(|t| t.width != width || t.height != height)
        {
            self.targets
                .insert(slot, Targets::new(&self.gpu.device, width, height, samples));
        }
        let t = &self.targets[&slot];
        if outputs.rgb {
            let resolved = t.rgb.create_view(&Default::default());
            let msaa = t
                .rgb_msaa
                .as_ref()
                .map(|m| m.create_view(&Default::default()));
            let (view, resolve) = match &msaa {
                Some(m) => (m, Some(&resolved)),
                None => (&resolved, None),
            };
            let zbuffer = t.zbuffer.create_view(&Default::default());
            self.camera_pass(
                encoder,
                &[color_attachment(view, resolve, BACKGROUND)],
                &zbuffer,
                &self.pipelines.rgb,
                slot,
                geometry,
            );
        }
        if outputs.depth || outputs.segmentation {
            let far = wgpu::Color {
                r: (view.far as f32).to_bits() as f64,
                g: 0.0,
                b: 0.0,
                a: 1.0,
            };
            let depth = t.depth.create_view(&Default::default());
            let seg = t.segmentation.create_view(&Default::default());
            let zbuffer = t
                .aux_zbuffer
                .as_ref()
                .unwrap_or(&t.zbuffer)
                .create_view(&Default::default());
            let attachments = [
                color_attachment(&depth, None, far),
                color_attachment(&seg, None, wgpu::Color::TRANSPARENT),
            ];
            self.camera_pass(
                encoder,
                &attachments,
                &zbuffer,
                &self.pipelines.aux,
                slot,
                geometry,
            );
        }
        copy_to_readback(encoder, t, outputs, width, height);
    }

    /// The frames of `views` from the mapped read-back buffers.
    fn read_frames(
        &self,
        views: Vec<CameraView>,
        outputs: Outputs,
    ) -> Result<Vec<Frame>, RenderError> {
        let mut frames = Vec::with_capacity(views.len());
        for (slot, camera) in views.into_iter().enumerate() {
            let t = &self.targets[&slot];
            let read = |k: usize| read_back(t, k);
            let word = |b: &[u8]| [b[0], b[1], b[2], b[3]];
            let rgb = if outputs.rgb {
                let rgba = read(0)?;
                let mut rgb = Vec::with_capacity(rgba.len() / 4 * 3);
                for pixel in rgba.chunks_exact(4) {
                    rgb.extend_from_slice(&pixel[..3]);
                }
                Some(rgb)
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
                camera,
                rgb,
                depth,
                segmentation,
            });
        }
        Ok(frames)
    }

    fn camera_pass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        attachments: &[Option<wgpu::RenderPassColorAttachment<'_>>],
        zbuffer: &wgpu::TextureView,
        pipeline: &wgpu::RenderPipeline,
        slot: usize,
        geometry: &SceneBuffers,
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("camera"),
            color_attachments: attachments,
            depth_stencil_attachment: Some(depth_attachment(zbuffer)),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        self.draw(
            &mut pass,
            pipeline,
            slot,
            geometry,
            &self.pipelines.shadow_bind_group,
            0..self.corner_count,
        );
    }

    fn shadow_pass(&self, encoder: &mut wgpu::CommandEncoder, geometry: &SceneBuffers) {
        let view = self.pipelines.shadow_map.create_view(&Default::default());
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shadow map"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        self.draw(
            &mut pass,
            &self.pipelines.shadow,
            MAX_CAMERAS,
            geometry,
            &self.pipelines.no_shadow_bind_group,
            self.shadow_casters.clone(),
        );
    }

    fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        pipeline: &wgpu::RenderPipeline,
        slot: usize,
        geometry: &SceneBuffers,
        shadow: &wgpu::BindGroup,
        corners_drawn: std::ops::Range<u32>,
    ) {
        pass.set_pipeline(pipeline);
        pass.set_bind_group(
            0,
            &self.pipelines.camera_bind_group,
            &[(slot as u64 * CAMERA_UNIFORM_SIZE) as u32],
        );
        pass.set_bind_group(1, &self.pipelines.bodies_bind_group, &[]);
        pass.set_bind_group(2, shadow, &[]);
        pass.set_vertex_buffer(0, geometry.vertices.slice(..));
        pass.set_index_buffer(geometry.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(corners_drawn, 0, 0..1);
    }

    /// Each body slot's pose now; `None` for a mark cell that has been removed.
    fn slot_poses(&self, world: &World) -> Vec<Option<Isometry3<f64>>> {
        self.body_slots
            .iter()
            .map(|slot| match slot {
                None => Some(Isometry3::identity()),
                Some((_, Some((set, cell)))) if !world.mark_visible(*set, *cell) => None,
                Some((handle, _)) => {
                    Some(pose_from_rapier(world.physics.bodies[*handle].position()))
                }
            })
            .collect()
    }

    /// The slots' transforms; a removed mark cell's collapses to nothing.
    fn upload_bodies(&self, poses: &[Option<Isometry3<f64>>]) {
        let mut bytes = Vec::with_capacity(poses.len() * 64);
        for pose in poses {
            push_matrix(
                &mut bytes,
                &pose.map_or(Matrix4::zeros(), |p| p.to_homogeneous()),
            );
        }
        self.gpu
            .queue
            .write_buffer(&self.pipelines.bodies_buffer, 0, &bytes);
    }

    fn upload_uniform(&self, slot: usize, view_proj: &Matrix4<f64>, view: &Matrix4<f64>) {
        let mut bytes = Vec::with_capacity(CAMERA_UNIFORM_SIZE as usize);
        push_matrix(&mut bytes, view_proj);
        push_matrix(&mut bytes, view);
        push_matrix(&mut bytes, &self.light_view_proj);
        let light = Vector3::from(self.light.direction).normalize();
        let strength = if self.options.shadows {
            SHADOW_STRENGTH
        } else {
            0.0
        };
        for v in [
            light.x as f32,
            light.y as f32,
            light.z as f32,
            AMBIENT,
            strength,
            0.002,
            0.0,
            0.0,
        ] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        let eye = view.try_inverse().map_or(Vector3::zeros(), |m| {
            m.fixed_view::<3, 1>(0, 3).into_owned()
        });
        for v in [
            eye.x as f32,
            eye.y as f32,
            eye.z as f32,
            0.0,
            self.light.color[0],
            self.light.color[1],
            self.light.color[2],
            self.light.intensity as f32,
        ] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        self.gpu.queue.write_buffer(
            &self.pipelines.camera_buffer,
            slot as u64 * CAMERA_UNIFORM_SIZE,
            &bytes,
        );
    }
}

fn msaa_samples(options: RenderOptions) -> u32 {
    if options.msaa {
        4
    } else {
        1
    }
}

fn color_attachment<'a>(
    view: &'a wgpu::TextureView,
    resolve: Option<&'a wgpu::TextureView>,
    clear: wgpu::Color,
) -> Option<wgpu::RenderPassColorAttachment<'a>> {
    Some(wgpu::RenderPassColorAttachment {
        view,
        depth_slice: None,
        resolve_target: resolve,
        ops: wgpu::Operations {
            load: wgpu::LoadOp::Clear(clear),
            store: wgpu::StoreOp::Store,
        },
    })
}

fn depth_attachment(view: &wgpu::TextureView) -> wgpu::RenderPassDepthStencilAttachment<'_> {
    wgpu::RenderPassDepthStencilAttachment {
        view,
        depth_ops: Some(wgpu::Operations {
            load: wgpu::LoadOp::Clear(1.0),
            store: wgpu::StoreOp::Discard,
        }),
        stencil_ops: None,
    }
}

/// The rows of readback buffer `k`, without the copy's row padding.
fn read_back(t: &Targets, k: usize) -> Result<Vec<u8>, RenderError> {
    let buffer = &t.readback[k];
    let data = buffer
        .slice(..)
        .get_mapped_range()
        .map_err(|e| RenderError::Gpu(e.to_string()))?;
    let (w, h) = (t.width as usize, t.height as usize);
    let mut rows = Vec::with_capacity(w * h * 4);
    for row in 0..h {
        let start = row * t.padded_row as usize;
        rows.extend_from_slice(&data[start..start + w * 4]);
    }
    drop(data);
    buffer.unmap();
    Ok(rows)
}

/// Column-major f32, as WGSL's mat4x4 reads it.
fn push_matrix(bytes: &mut Vec<u8>, m: &Matrix4<f64>) {
    for v in m.iter() {
        bytes.extend_from_slice(&(*v as f32).to_le_bytes());
    }
}

/// Copies the wanted outputs of targets `t` to their read-back buffers.
fn copy_to_readback(
    encoder: &mut wgpu::CommandEncoder,
    t: &Targets,
    outputs: Outputs,
    width: u32,
    height: u32,
) {
    let wanted = [outputs.rgb, outputs.depth, outputs.segmentation];
    let textures = [&t.rgb, &t.depth, &t.segmentation];
    for k in (0..3).filter(|&k| wanted[k]) {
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

/// The views of the requested cameras, each checked (size, name).
/// With the legacy appearance the scene's cameras are first mapped to their old poses (a no-op for
/// cameras already mapped, as [`crate::engine::Env`] does for recordings).
fn camera_views(
    world: &World,
    requests: &[CameraRequest],
    appearance: super::Appearance,
) -> Result<Vec<CameraView>, RenderError> {
    let mapped;
    let world_cameras = if appearance == super::Appearance::Rlbench {
        &world.cameras
    } else {
        mapped = appearance.cameras(&world.cameras);
        &mapped
    };
    let mut views = Vec::with_capacity(requests.len());
    for request in requests {
        if !(1..=4096).contains(&request.width) || !(1..=4096).contains(&request.height) {
            return Err(RenderError::Input(format!(
                "camera '{}': image size {}x{} is not in 1..=4096",
                request.name, request.width, request.height
            )));
        }
        let view = super::camera::view_of(
            world,
            world_cameras,
            &request.name,
            request.width,
            request.height,
        )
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
    Ok(views)
}

/// Where the light's view is aimed for an episode: the mean of the bodies' positions at load.
fn scene_centre(world: &World, parts: &[crate::sim::world::RenderPart]) -> Point3<f64> {
    let mut centre = Vector3::zeros();
    for part in parts {
        centre += pose_from_rapier(world.physics.bodies[part.body].position())
            .translation
            .vector;
    }
    Point3::from(centre / f64::max(parts.len() as f64, 1.0))
}
