//! The passes of the pipeline, one module each: its pipelines, its bindings (named [`Slot`]s,
//! checked against the WGSL by naga reflection in the tests below) and how it records itself.
//! [`crate::renderer`] keeps the modes, the targets and the pass order.
//!
//! * [`projection`]: the LEAN G-buffer (geometry; groups of [`geometry`]).
//! * [`forward`]: the control's forward lighting (geometry).
//! * [`jimenez`]: Jimenez's blur, C's and LCB's.
//! * [`blur`]: the thesis's bilateral blur.
//! * [`cascade`]: the sum-of-Gaussians cascade either blur runs in.
//! * [`brdf`]: LEAN specular from the blurred moments, plus the blurred diffuse.
//! * [`composite`]: the control's final image.
//! * [`diff`]: the absolute difference of two images.
//! * [`reference`]: the supersampled ground truth's samples and their sums.
//!
//! The compute passes, run on their own rather than in a frame (public, re-exported at the
//! crate root):
//!
//! * [`compute_blur`]: the bilateral blur's compute variant, one direction, timed.
//! * [`generate`]: the LEAN pair's MIP chain generated on the GPU.
//! * [`evaluate`]: the shading functions evaluated on given inputs, for their CPU twins.

pub(crate) mod blur;
pub(crate) mod brdf;
pub(crate) mod cascade;
pub(crate) mod composite;
pub mod compute_blur;
pub(crate) mod diff;
pub mod evaluate;
pub(crate) mod forward;
pub mod generate;
pub(crate) mod geometry;
pub(crate) mod jimenez;
pub(crate) mod projection;
pub(crate) mod reference;

use lean_shaders::Pass;

use crate::gpu::Gpu;
use crate::mesh::Vertex;
use crate::scene::GpuMesh;
use crate::targets::DEPTH;
use crate::timing::Timer;

/// One binding of a pass: where it is and what the WGSL calls it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Slot {
    pub group: u32,
    pub binding: u32,
    pub name: &'static str,
}

impl Slot {
    pub const fn new(group: u32, binding: u32, name: &'static str) -> Self {
        Self {
            group,
            binding,
            name,
        }
    }

    /// A bind-group entry of this slot.
    pub fn bind(self, resource: wgpu::BindingResource<'_>) -> (u32, wgpu::BindingResource<'_>) {
        (self.binding, resource)
    }
}

/// The uniform buffers of one frame (`types.wgsl`: `Frame`, `Object`, `Material`).
pub(crate) struct FrameUniforms {
    pub frame: wgpu::Buffer,
    pub object: wgpu::Buffer,
    pub material: wgpu::Buffer,
}

/// How a pass starts with one of its colour targets.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Start {
    Clear(wgpu::Color),
    /// Keep what is there (the cascade's accumulators add by blending).
    Keep,
}

impl Start {
    pub const CLEAR: Start = Start::Clear(wgpu::Color::TRANSPARENT);
}

/// Records the passes of one frame into a command encoder, each timed.
pub(crate) struct Recorder<'a> {
    pub gpu: &'a Gpu,
    enc: wgpu::CommandEncoder,
    timer: &'a mut Timer,
}

impl<'a> Recorder<'a> {
    pub fn new(gpu: &'a Gpu, timer: &'a mut Timer) -> Self {
        timer.reset();
        let enc = gpu.device.create_command_encoder(&Default::default());
        Self { gpu, enc, timer }
    }

    /// Submit the passes and read their times.
    pub fn submit(mut self) -> Vec<(String, f64)> {
        self.timer.resolve(&mut self.enc);
        self.gpu.queue.submit([self.enc.finish()]);
        self.timer.read(self.gpu)
    }

    /// A fullscreen triangle with `pipeline` and bind group 0, into `targets`, limited to
    /// `scissor` (x, y, w, h) if given.
    pub fn fullscreen(
        &mut self,
        name: &str,
        pipeline: &wgpu::RenderPipeline,
        group: &wgpu::BindGroup,
        targets: &[(&wgpu::TextureView, Start)],
        scissor: Option<[u32; 4]>,
    ) {
        let attachments = attachments(targets);
        let mut pass = self.enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(name),
            color_attachments: &attachments,
            depth_stencil_attachment: None,
            timestamp_writes: self.timer.render_pass(name),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, group, &[]);
        if let Some([x, y, w, h]) = scissor {
            pass.set_scissor_rect(x, y, w, h);
        }
        pass.draw(0..3, 0..1);
    }

    /// A compute pass of `pipeline` with bind group 0, `groups` workgroups in x and y.
    pub fn compute(
        &mut self,
        name: &str,
        pipeline: &wgpu::ComputePipeline,
        group: &wgpu::BindGroup,
        (x, y): (u32, u32),
    ) {
        let mut pass = self.enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(name),
            timestamp_writes: self.timer.compute_pass(name),
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.dispatch_workgroups(x, y, 1);
    }

    /// The mesh drawn with a geometry pass's `pipeline` and its two bind groups into
    /// `targets`, depth-tested against `depth` (cleared).
    pub fn geometry(
        &mut self,
        name: &str,
        pipeline: &wgpu::RenderPipeline,
        groups: [&wgpu::BindGroup; 2],
        mesh: &GpuMesh,
        targets: &[(&wgpu::TextureView, Start)],
        depth: &wgpu::TextureView,
    ) {
        let attachments = attachments(targets);
        let mut pass = self.enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(name),
            color_attachments: &attachments,
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: self.timer.render_pass(name),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(pipeline);
        for (i, g) in groups.into_iter().enumerate() {
            pass.set_bind_group(i as u32, g, &[]);
        }
        pass.set_vertex_buffer(0, mesh.vertices.slice(..));
        pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..mesh.index_count, 0, 0..1);
    }
}

fn attachments<'v>(
    targets: &[(&'v wgpu::TextureView, Start)],
) -> Vec<Option<wgpu::RenderPassColorAttachment<'v>>> {
    targets
        .iter()
        .map(|(view, start)| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: match start {
                        Start::Clear(c) => wgpu::LoadOp::Clear(*c),
                        Start::Keep => wgpu::LoadOp::Load,
                    },
                    store: wgpu::StoreOp::Store,
                },
            })
        })
        .collect()
}

pub(crate) fn module(gpu: &Gpu, pass: Pass) -> wgpu::ShaderModule {
    gpu.device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(pass.name()),
            source: wgpu::ShaderSource::Wgsl(pass.source().into()),
        })
}

/// A compute pipeline of `m` at `entry`, its layout from the shader.
pub(crate) fn compute_pipeline(
    gpu: &Gpu,
    m: &wgpu::ShaderModule,
    entry: &str,
) -> wgpu::ComputePipeline {
    gpu.device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: None,
            module: m,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        })
}

/// A colour target the pass adds to (the cascade's accumulators).
pub(crate) fn additive(format: wgpu::TextureFormat) -> Option<wgpu::ColorTargetState> {
    let add = wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    };
    Some(wgpu::ColorTargetState {
        format,
        blend: Some(wgpu::BlendState {
            color: add,
            alpha: add,
        }),
        write_mask: wgpu::ColorWrites::ALL,
    })
}

/// A colour target the pass overwrites.
pub(crate) fn plain(format: wgpu::TextureFormat) -> Option<wgpu::ColorTargetState> {
    Some(format.into())
}

/// A fullscreen-triangle pipeline (`fullscreen.wgsl`'s vertex stage) with fragment `entry`.
pub(crate) fn fullscreen_pipeline(
    gpu: &Gpu,
    m: &wgpu::ShaderModule,
    entry: &str,
    targets: &[Option<wgpu::ColorTargetState>],
) -> wgpu::RenderPipeline {
    gpu.device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(entry),
            layout: None,
            vertex: wgpu::VertexState {
                module: m,
                entry_point: Some("vs_fullscreen"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: m,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                targets,
            }),
            multiview_mask: None,
            cache: None,
        })
}

/// A mesh pipeline (`geometry.wgsl`'s vertex layout), depth-tested, both faces drawn.
pub(crate) fn geometry_pipeline(
    gpu: &Gpu,
    m: &wgpu::ShaderModule,
    (vs, fs): (&str, &str),
    targets: &[Option<wgpu::ColorTargetState>],
) -> wgpu::RenderPipeline {
    let attributes =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x2];
    gpu.device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(fs),
            layout: None,
            vertex: wgpu::VertexState {
                module: m,
                entry_point: Some(vs),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attributes,
                })],
            },
            // The shared teapot is not closed: draw both sides (the shaders flip back faces).
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: m,
                entry_point: Some(fs),
                compilation_options: Default::default(),
                targets,
            }),
            multiview_mask: None,
            cache: None,
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use lean_shaders::reflect;

    /// Every binding a pass module names is where its WGSL declares it, under that name, and
    /// every binding the WGSL declares is named by the module (no literal left behind).
    #[test]
    fn every_slot_matches_the_wgsl() {
        for (pass, slots) in [
            (Pass::Projection, projection::SLOTS.to_vec()),
            (Pass::Forward, forward::SLOTS.to_vec()),
            (Pass::Jimenez, jimenez::SLOTS.to_vec()),
            (Pass::Composite, composite::SLOTS.to_vec()),
            (Pass::Blur, blur::SLOTS.to_vec()),
            (Pass::Brdf, brdf::SLOTS.to_vec()),
            (Pass::Diff, diff::SLOTS.to_vec()),
            (Pass::Reference, reference::SLOTS.to_vec()),
            (Pass::Accumulate, reference::ACCUMULATE_SLOTS.to_vec()),
            (Pass::BlurCompute, compute_blur::SLOTS.to_vec()),
            (Pass::LeanGenerate, generate::SLOTS.to_vec()),
            (Pass::Evaluate, evaluate::SLOTS.to_vec()),
        ] {
            let module = lean_shaders::validate(pass).unwrap().module;
            let mut declared: Vec<(u32, u32, String)> = reflect::bindings(&module)
                .into_iter()
                .map(|b| (b.group, b.binding, b.name))
                .collect();
            let mut named: Vec<(u32, u32, String)> = slots
                .iter()
                .map(|s| (s.group, s.binding, s.name.to_string()))
                .collect();
            declared.sort();
            named.sort();
            named.dedup();
            assert_eq!(named, declared, "{}", pass.name());
        }
    }
}
