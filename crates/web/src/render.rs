//! The wgpu renderer: a lit, smooth-shaded mesh with an optional wireframe overlay, 4x MSAA (one
//! sample per pixel in fast frames, while the shell finds frames slow during an interaction).
//!
//! It receives plain buffers (positions, normals, (u,v), indices) and never walks connectivity.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

/// One vertex as uploaded: position, normal, (u,v).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct GpuVertex {
    /// Position.
    pub pos: [f32; 3],
    /// Unit normal.
    pub normal: [f32; 3],
    /// Parameter coordinates (zero until a parameterization exists).
    pub uv: [f32; 2],
    /// 1 inside the region of interest (tinted, streamlines drawn), 0 outside.
    pub region: f32,
}

/// A vertex of a stroke polyline (line list).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct LineVertex {
    /// Position.
    pub pos: [f32; 3],
    /// Linear RGB colour.
    pub color: [f32; 3],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Globals {
    clip_from_world: [[f32; 4]; 4],
    eye: [f32; 4],
    params: [f32; 4],
    viewport: [f32; 4],
}

/// Which browser graphics API was asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BackendChoice {
    /// WebGPU when the browser offers it, else WebGL2.
    Auto,
    /// WebGL2 only.
    Gl,
    /// WebGPU only (fails where it is missing).
    WebGpu,
}

impl BackendChoice {
    /// Parses the `?backend=` option; unknown values mean `Auto`.
    pub fn parse(s: &str) -> Self {
        match s.to_ascii_lowercase().as_str() {
            "gl" | "webgl" | "webgl2" => Self::Gl,
            "webgpu" | "gpu" => Self::WebGpu,
            _ => Self::Auto,
        }
    }
}

/// Samples per pixel of a full-quality frame; fast frames ([`Renderer::set_fast`]) take 1.
const SAMPLES: u32 = 4;
/// Fast frames are drawn this many times smaller each way.
const FAST_DIVISOR: u32 = 2;
const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth24Plus;

/// The pipelines of one sample count.
struct Pipelines {
    mesh: wgpu::RenderPipeline,
    wire: wgpu::RenderPipeline,
    line: wgpu::RenderPipeline,
}

struct MeshBuffers {
    vertices: wgpu::Buffer,
    /// What `vertices` and `triangles` hold (so a rewrite sends only the range that changed).
    vertex_copy: Vec<GpuVertex>,
    triangle_copy: Vec<u32>,
    triangles: wgpu::Buffer,
    triangle_count: u32,
    edges: wgpu::Buffer,
    edge_count: u32,
}

const VERTEX_USAGE: wgpu::BufferUsages =
    wgpu::BufferUsages::VERTEX.union(wgpu::BufferUsages::COPY_DST);
const INDEX_USAGE: wgpu::BufferUsages =
    wgpu::BufferUsages::INDEX.union(wgpu::BufferUsages::COPY_DST);

/// Brings a GPU buffer and its copy to `new`, sending only the range from the first to the last
/// element that differs (bitwise, the elements past the old length counting as different). A
/// buffer too small for `new` is made anew with a quarter more room, so a mesh that keeps
/// growing a little (corners regrouped at creases) is not reallocated at every preview.
fn rewrite<T: Pod>(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    (buffer, copy): (&mut wgpu::Buffer, &mut Vec<T>),
    new: &[T],
    usage: wgpu::BufferUsages,
) {
    let size = std::mem::size_of::<T>();
    if std::mem::size_of_val(new) as u64 > buffer.size() {
        let mut room: Vec<T> = Vec::with_capacity(new.len() + new.len() / 4);
        room.extend_from_slice(new);
        room.resize(new.len() + new.len() / 4, T::zeroed());
        *buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: None,
            contents: bytemuck::cast_slice(&room),
            usage,
        });
        *copy = new.to_vec();
        return;
    }
    let kept = copy.len().min(new.len());
    let differs = |i: &usize| bytemuck::bytes_of(&copy[*i]) != bytemuck::bytes_of(&new[*i]);
    let first = (0..kept).find(differs).unwrap_or(kept);
    let last = if new.len() > kept {
        new.len() - 1
    } else {
        match (first..kept).rev().find(differs) {
            Some(l) => l,
            None => {
                copy.truncate(new.len());
                return;
            }
        }
    };
    queue.write_buffer(
        buffer,
        (first * size) as u64,
        bytemuck::cast_slice(&new[first..=last]),
    );
    copy.truncate(first);
    copy.extend_from_slice(&new[first..]);
}

/// GPU state for one canvas.
pub struct Renderer {
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    config: wgpu::SurfaceConfiguration,
    max_dim: u32,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    /// 4x MSAA, and 1 sample.
    full: Pipelines,
    fast_pipelines: Pipelines,
    /// The multisampled colour and depth targets, and the single-sampled depth target.
    targets: (wgpu::TextureView, wgpu::TextureView, wgpu::TextureView),
    /// Draws with one sample per pixel at half the resolution (a software rasterizer takes 3-4x
    /// less time for one sample per pixel; the compositor's read-back of the canvas after each
    /// frame, which dominates then, shrinks with the pixels: frame intervals 35-45% shorter).
    fast: bool,
    /// The view's pixel size (the surface's in full-quality frames).
    size: (u32, u32),
    /// Whether the shaders encode their output as sRGB (the surface's format is not sRGB).
    encode_srgb: bool,
    mesh: Option<MeshBuffers>,
    /// The line list, how many of its vertices are drawn bold, and its length.
    lines: Option<(wgpu::Buffer, u32, u32)>,
    backend_name: String,
    /// Set when the device reports that it was lost.
    lost: Arc<AtomicBool>,
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("backend", &self.backend_name)
            .finish_non_exhaustive()
    }
}

impl Renderer {
    /// Creates the device and pipelines for `canvas` (its current pixel size is used).
    pub async fn new(
        canvas: web_sys::HtmlCanvasElement,
        choice: BackendChoice,
    ) -> Result<Self, String> {
        let backends = match choice {
            BackendChoice::Gl => wgpu::Backends::GL,
            BackendChoice::WebGpu => wgpu::Backends::BROWSER_WEBGPU,
            BackendChoice::Auto => wgpu::Backends::GL | wgpu::Backends::BROWSER_WEBGPU,
        };
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = backends;
        let instance = wgpu::util::new_instance_with_webgpu_detection(desc).await;
        let (w, h) = (canvas.width().max(1), canvas.height().max(1));
        let surface = instance
            .create_surface(wgpu::SurfaceTarget::Canvas(canvas))
            .map_err(|e| format!("this browser cannot draw 3D graphics here ({e})"))?;
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: Some(&surface),
                apply_limit_buckets: false,
            })
            .await
            .map_err(|e| format!("no graphics adapter ({e})"))?;
        let info = adapter.get_info();
        let limits = wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits());
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("streamform"),
                required_features: wgpu::Features::empty(),
                required_limits: limits.clone(),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| format!("graphics device unavailable ({e})"))?;
        // A lost device (a driver reset, the GPU process restarting) is reported to the page,
        // which makes a new renderer; an error the device does not raise at a call (wgpu's
        // default handler panics, which would stop the page) is logged instead.
        let lost = Arc::new(AtomicBool::new(false));
        let flag = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            web_sys::console::warn_1(
                &format!("graphics device lost ({reason:?}): {message}").into(),
            );
            flag.store(true, Ordering::Relaxed);
        });
        device.on_uncaptured_error(Arc::new(|e| {
            web_sys::console::error_1(&format!("graphics error: {e}").into());
        }));
        let mut config = surface
            .get_default_config(&adapter, w, h)
            .ok_or_else(|| "the canvas surface is not supported by this adapter".to_string())?;
        config.present_mode = wgpu::PresentMode::Fifo;
        // The shaders write sRGB-encoded colours into a plain (non-sRGB) surface where there is
        // one: WebGPU canvases have only plain formats (their default would show the linear
        // colours unencoded, too dark), and on WebGL2 an sRGB surface costs a full-screen
        // conversion pass per frame (with SwiftShader at 1030 x 713, a frame's read-back by the
        // compositor took 47.5-56.7 ms with it, 43.6-54.5 without, in alternating runs).
        let caps = surface.get_capabilities(&adapter);
        if let Some(&plain) = caps.formats.iter().find(|f| !f.is_srgb()) {
            config.format = plain;
        }
        let encode_srgb = !config.format.is_srgb();
        surface.configure(&device, &config);

        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attrs =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Float32];
        let vbl = [Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GpuVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &attrs,
        })];
        let line_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let line_vbl = [Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<LineVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &line_attrs,
        })];
        let pipeline_with = |vs: &str,
                             fs: &str,
                             topology,
                             blend,
                             write_depth,
                             buffers: &[Option<wgpu::VertexBufferLayout>],
                             samples: u32| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(vs),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH,
                    depth_write_enabled: Some(write_depth),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: samples,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: config.format,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let pipelines = |samples: u32| Pipelines {
            line: pipeline_with(
                "vs_line",
                "fs_line",
                wgpu::PrimitiveTopology::LineList,
                None,
                true,
                &line_vbl,
                samples,
            ),
            mesh: pipeline_with(
                "vs_mesh",
                "fs_mesh",
                wgpu::PrimitiveTopology::TriangleList,
                None,
                true,
                &vbl,
                samples,
            ),
            wire: pipeline_with(
                "vs_wire",
                "fs_wire",
                wgpu::PrimitiveTopology::LineList,
                Some(wgpu::BlendState::ALPHA_BLENDING),
                false,
                &vbl,
                samples,
            ),
        };
        let (full, fast_pipelines) = (pipelines(SAMPLES), pipelines(1));
        let targets = make_targets(&device, &config);
        let backend_name = format!("{:?}", info.backend);
        let size = (config.width, config.height);
        Ok(Self {
            surface,
            device,
            queue,
            config,
            max_dim: limits.max_texture_dimension_2d,
            globals,
            bind_group,
            full,
            fast_pipelines,
            targets,
            fast: false,
            size,
            encode_srgb,
            mesh: None,
            lines: None,
            backend_name,
            lost,
        })
    }

    /// The background colour as the surface stores it (linear 0.016, 0.018, 0.024).
    fn background(&self) -> wgpu::Color {
        let c = |x: f64| if self.encode_srgb { srgb_encode(x) } else { x };
        wgpu::Color {
            r: c(0.016),
            g: c(0.018),
            b: c(0.024),
            a: 1.0,
        }
    }

    /// Whether the device reported that it was lost (then nothing more is drawn with it).
    pub fn lost(&self) -> bool {
        self.lost.load(Ordering::Relaxed)
    }

    /// Marks the device lost (the page learnt it from the canvas: a lost WebGL2 context).
    pub fn set_lost(&self) {
        self.lost.store(true, Ordering::Relaxed);
    }

    /// Destroys the device, as a driver reset would lose it (for tests of the recovery).
    pub fn destroy_device(&self) {
        self.device.destroy();
    }

    /// Graphics API in use ("Gl" or "BrowserWebGpu").
    pub fn backend_name(&self) -> &str {
        &self.backend_name
    }

    /// Draws fast frames (`true`: one sample per pixel, on a canvas of half the resolution each
    /// way, which the page shows stretched) or full-quality ones (4x MSAA at full resolution);
    /// returns whether that changed.
    pub fn set_fast(&mut self, on: bool) -> bool {
        let changed = self.fast != on;
        self.fast = on;
        if changed {
            self.configure();
        }
        changed
    }

    /// Whether frames are drawn fast.
    pub fn fast(&self) -> bool {
        self.fast
    }

    /// Reconfigures for a new pixel size (clamped to what the device supports).
    pub fn resize(&mut self, width: u32, height: u32) -> (u32, u32) {
        let size = (width.clamp(1, self.max_dim), height.clamp(1, self.max_dim));
        if size != self.size {
            self.size = size;
            self.configure();
        }
        size
    }

    /// The surface's (and the canvas's) pixel size for the current size and frame kind.
    pub fn surface_size(&self) -> (u32, u32) {
        if self.fast {
            (
                self.size.0.div_ceil(FAST_DIVISOR),
                self.size.1.div_ceil(FAST_DIVISOR),
            )
        } else {
            self.size
        }
    }

    /// Configures the surface (which sets the canvas's pixel size) and the targets for
    /// [`Renderer::surface_size`].
    fn configure(&mut self) {
        let (w, h) = self.surface_size();
        if (w, h) != (self.config.width, self.config.height) {
            self.config.width = w;
            self.config.height = h;
            self.surface.configure(&self.device, &self.config);
            self.targets = make_targets(&self.device, &self.config);
        }
    }

    /// The view's pixel size: that of full-quality frames, in which pointer positions are given
    /// (fast frames are drawn at [`Renderer::surface_size`]).
    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    /// Uploads a mesh (replacing the previous one).
    pub fn set_mesh(&mut self, vertices: &[GpuVertex], triangles: &[u32], edges: &[u32]) {
        let make = |label, contents: &[u8], usage| {
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage,
                })
        };
        self.mesh = Some(MeshBuffers {
            vertices: make("vertices", bytemuck::cast_slice(vertices), VERTEX_USAGE),
            vertex_copy: vertices.to_vec(),
            triangle_copy: triangles.to_vec(),
            triangles: make("triangles", bytemuck::cast_slice(triangles), INDEX_USAGE),
            triangle_count: triangles.len() as u32,
            edges: make(
                "edges",
                bytemuck::cast_slice(edges),
                wgpu::BufferUsages::INDEX,
            ),
            edge_count: edges.len() as u32,
        });
    }

    /// Rewrites the vertices of the mesh on display in place (same count, same triangles),
    /// sending only the range that changed; returns `false` (nothing done) when there is no such
    /// mesh.
    pub fn set_vertices(&mut self, vertices: &[GpuVertex]) -> bool {
        match &mut self.mesh {
            Some(m) if m.vertex_copy.len() == vertices.len() => {
                rewrite(
                    &self.device,
                    &self.queue,
                    (&mut m.vertices, &mut m.vertex_copy),
                    vertices,
                    VERTEX_USAGE,
                );
                true
            }
            _ => false,
        }
    }

    /// Replaces the vertices and triangles of the mesh on display, keeping its wireframe (whose
    /// indices must still be valid), sending only what changed; returns `false` (nothing done)
    /// when there is no mesh.
    pub fn set_vertices_and_triangles(
        &mut self,
        vertices: &[GpuVertex],
        triangles: &[u32],
    ) -> bool {
        let Some(m) = &mut self.mesh else {
            return false;
        };
        let (d, q) = (&self.device, &self.queue);
        rewrite(
            d,
            q,
            (&mut m.vertices, &mut m.vertex_copy),
            vertices,
            VERTEX_USAGE,
        );
        rewrite(
            d,
            q,
            (&mut m.triangles, &mut m.triangle_copy),
            triangles,
            INDEX_USAGE,
        );
        m.triangle_count = triangles.len() as u32;
        true
    }

    /// Uploads stroke polylines (a line list; empty removes them): the first `bold` vertices
    /// are drawn bold (strokes), the rest of medium weight (the field's arrows).
    pub fn set_lines(&mut self, lines: &[LineVertex], bold: usize) {
        let bold = bold.min(lines.len()) as u32;
        self.lines = (!lines.is_empty()).then(|| {
            let b = self
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("lines"),
                    contents: bytemuck::cast_slice(lines),
                    usage: wgpu::BufferUsages::VERTEX,
                });
            (b, bold, lines.len() as u32)
        });
    }

    /// Draws one frame. Returns false when the surface could not give a frame (it is reconfigured
    /// and the caller should try again next animation frame).
    pub fn render(
        &mut self,
        clip_from_world: glam::Mat4,
        eye: glam::Vec3,
        wireframe: bool,
        grid_density: f32,
    ) -> bool {
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.device, &self.config);
                return false;
            }
            _ => return false,
        };
        let g = Globals {
            clip_from_world: clip_from_world.to_cols_array_2d(),
            eye: eye.extend(1.0).to_array(),
            params: [
                0.35,
                2e-5,
                grid_density,
                if self.encode_srgb { 1.0 } else { 0.0 },
            ],
            viewport: [
                self.config.width as f32,
                self.config.height as f32,
                0.0,
                0.0,
            ],
        };
        self.queue
            .write_buffer(&self.globals, 0, bytemuck::bytes_of(&g));
        let view = frame
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        // Full quality: multisampled, resolved into the frame; fast: straight into the frame.
        let (color, resolve, depth, store, p) = if self.fast {
            (
                &view,
                None,
                &self.targets.2,
                wgpu::StoreOp::Store,
                &self.fast_pipelines,
            )
        } else {
            (
                &self.targets.0,
                Some(&view),
                &self.targets.1,
                wgpu::StoreOp::Discard,
                &self.full,
            )
        };
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("main"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: color,
                    depth_slice: None,
                    resolve_target: resolve,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(self.background()),
                        store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: depth,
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
            if let Some(m) = &self.mesh {
                pass.set_bind_group(0, &self.bind_group, &[]);
                pass.set_vertex_buffer(0, m.vertices.slice(..));
                pass.set_pipeline(&p.mesh);
                pass.set_index_buffer(m.triangles.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..m.triangle_count, 0, 0..1);
                if wireframe && m.edge_count > 0 {
                    pass.set_pipeline(&p.wire);
                    pass.set_index_buffer(m.edges.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..m.edge_count, 0, 0..1);
                }
            }
            if let Some((b, bold, n)) = &self.lines {
                pass.set_bind_group(0, &self.bind_group, &[]);
                pass.set_pipeline(&p.line);
                pass.set_vertex_buffer(0, b.slice(..));
                if *bold > 0 {
                    pass.draw(0..*bold, 0..9);
                }
                // The rest medium: the middle row and column of the 3 x 3 offsets (a plus).
                if *n > *bold {
                    pass.draw(*bold..*n, 3..6);
                    pass.draw(*bold..*n, 1..2);
                    pass.draw(*bold..*n, 7..8);
                }
            }
        }
        self.queue.submit(Some(enc.finish()));
        self.queue.present(frame);
        true
    }
}

/// The sRGB transfer function (linear 0..1 to encoded 0..1), as the shaders' `output`.
fn srgb_encode(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

fn make_targets(
    device: &wgpu::Device,
    config: &wgpu::SurfaceConfiguration,
) -> (wgpu::TextureView, wgpu::TextureView, wgpu::TextureView) {
    let size = wgpu::Extent3d {
        width: config.width,
        height: config.height,
        depth_or_array_layers: 1,
    };
    let make = |label, format, samples| {
        device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&wgpu::TextureViewDescriptor::default())
    };
    (
        make("msaa", config.format, SAMPLES),
        make("depth", DEPTH, SAMPLES),
        make("depth1", DEPTH, 1),
    )
}
