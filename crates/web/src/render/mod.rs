//! The wgpu renderer: a lit, smooth-shaded mesh with an optional wireframe overlay, 4x MSAA (one
//! sample per pixel in fast frames, while the shell finds frames slow during an interaction).
//!
//! It receives plain buffers (positions, normals, (u,v), indices) and never walks connectivity.
//!
//! No buffer is made larger than the device allows (`max_buffer_size`, and
//! `max_storage_buffer_binding_size` where there is one): a mesh whose buffers would be is drawn
//! in chunks of its triangles, each with its own vertices. Buffers are made and filled inside
//! error scopes, so that a device that cannot hold them (out of memory) is reported as a message
//! ([`Renderer::take_failure`]) instead of stopping the page.

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use bytemuck::{Pod, Zeroable};

/// The vertex layouts are the editor's (it makes the buffers' contents).
pub use streamform_editor::editor::{DisplayVertex as GpuVertex, LineVertex};

mod buffers;
use buffers::*;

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
    /// What the device could not do (a buffer it had no memory for), until taken.
    failure: Failure,
    /// A smaller limit on buffer sizes than the device's (tests of chunked meshes).
    buffer_cap: Option<u64>,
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
            failure: Rc::new(RefCell::new(None)),
            buffer_cap: None,
        })
    }

    /// The largest buffer made (bytes): the device's `max_buffer_size`, and its
    /// `max_storage_buffer_binding_size` where it has storage buffers (a smaller one where a
    /// test set it, [`Renderer::set_buffer_cap`]).
    pub fn buffer_limit(&self) -> u64 {
        let l = self.device.limits();
        let storage = Some(l.max_storage_buffer_binding_size).filter(|&s| s > 0);
        [Some(l.max_buffer_size), storage, self.buffer_cap]
            .into_iter()
            .flatten()
            .min()
            .unwrap_or(l.max_buffer_size)
            .max(1024)
            / 4
            * 4
    }

    /// Makes buffers of at most `bytes` (at least 1 KB; `None`: the device's limits), so that
    /// tests can have a small mesh drawn in chunks.
    pub fn set_buffer_cap(&mut self, bytes: Option<u64>) {
        self.buffer_cap = bytes;
    }

    /// How many chunks the mesh on display is drawn in (0 without a mesh).
    pub fn chunk_count(&self) -> usize {
        self.mesh.as_ref().map_or(0, |m| m.chunks.len())
    }

    /// What the device could not do since the last call (e.g. a buffer it had no memory for),
    /// once: the mesh it was making is dropped (not drawn) then.
    pub fn take_failure(&mut self) -> Option<String> {
        let f = self.failure.borrow_mut().take();
        if f.is_some() {
            self.mesh = None;
            self.lines = None;
        }
        f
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

    /// Uploads a mesh (replacing the previous one): in one chunk when its buffers fit the
    /// device's limits, else in chunks of its triangles. The previous mesh's buffers go first.
    pub fn set_mesh(&mut self, vertices: &[GpuVertex], triangles: &[u32], edges: &[u32]) {
        self.mesh = None;
        if triangles.is_empty() || vertices.is_empty() {
            return;
        }
        let limit = self.buffer_limit();
        let (d, q, f) = (&self.device, &self.queue, &self.failure);
        let fits = [
            std::mem::size_of_val(vertices),
            std::mem::size_of_val(triangles),
            std::mem::size_of_val(edges),
        ]
        .iter()
        .all(|&b| b as u64 <= limit);
        let make = |label, data: &[u8], usage| make_buffer(d, q, f, (label, data, usage), limit);
        let mut chunks = Vec::new();
        if fits {
            if let (Some(v), Some(t)) = (
                make("vertices", bytemuck::cast_slice(vertices), VERTEX_USAGE),
                make("triangles", bytemuck::cast_slice(triangles), INDEX_USAGE),
            ) {
                chunks.push(Chunk {
                    vertices: v,
                    triangles: t,
                    triangle_count: triangles.len() as u32,
                    edges: (!edges.is_empty())
                        .then(|| make("edges", bytemuck::cast_slice(edges), INDEX_USAGE))
                        .flatten(),
                    edge_count: edges.len() as u32,
                    global: Vec::new(),
                });
            }
        } else {
            for (tris, global, wire) in split_mesh(vertices.len(), triangles, edges, limit) {
                let local = gather(vertices, &global);
                if let (Some(v), Some(t)) = (
                    make("vertices", bytemuck::cast_slice(&local), VERTEX_USAGE),
                    make("triangles", bytemuck::cast_slice(&tris), INDEX_USAGE),
                ) {
                    chunks.push(Chunk {
                        vertices: v,
                        triangles: t,
                        triangle_count: tris.len() as u32,
                        edges: (!wire.is_empty())
                            .then(|| make("edges", bytemuck::cast_slice(&wire), INDEX_USAGE))
                            .flatten(),
                        edge_count: wire.len() as u32,
                        global,
                    });
                }
            }
        }
        let single = fits && chunks.len() == 1;
        self.mesh = Some(MeshBuffers {
            chunks,
            proxy: None,
            vertex_copy: if single {
                vertices.to_vec()
            } else {
                Vec::new()
            },
            triangle_copy: if single {
                triangles.to_vec()
            } else {
                Vec::new()
            },
            vertex_count: vertices.len(),
        });
    }

    /// Rewrites the vertices of the mesh on display in place (same count, same triangles),
    /// sending only the range that changed (every chunk's vertices when it is drawn in several);
    /// returns `false` (nothing done) when there is no such mesh.
    pub fn set_vertices(&mut self, vertices: &[GpuVertex]) -> bool {
        let limit = self.buffer_limit();
        let ctx = (&self.device, &self.queue, &self.failure);
        let Some(m) = self
            .mesh
            .as_mut()
            .filter(|m| m.vertex_count == vertices.len())
        else {
            return false;
        };
        m.proxy = None;
        match m.chunks.as_mut_slice() {
            [one] if one.global.is_empty() => rewrite(
                ctx,
                (&mut one.vertices, &mut m.vertex_copy),
                vertices,
                VERTEX_USAGE,
                limit,
            ),
            chunks => {
                for c in chunks {
                    let local = gather(vertices, &c.global);
                    write_pieces(ctx.1, &c.vertices, 0, bytemuck::cast_slice(&local));
                }
                true
            }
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
        let limit = self.buffer_limit();
        let ctx = (&self.device, &self.queue, &self.failure);
        // (A mesh drawn in chunks is made anew by the caller.)
        let Some(m) = self.mesh.as_mut() else {
            return false;
        };
        m.proxy = None;
        let [one] = m.chunks.as_mut_slice() else {
            return false;
        };
        let fits = |b: usize| b as u64 <= limit;
        if !one.global.is_empty()
            || !fits(std::mem::size_of_val(vertices))
            || !fits(std::mem::size_of_val(triangles))
        {
            return false;
        }
        let done = rewrite(
            ctx,
            (&mut one.vertices, &mut m.vertex_copy),
            vertices,
            VERTEX_USAGE,
            limit,
        ) && rewrite(
            ctx,
            (&mut one.triangles, &mut m.triangle_copy),
            triangles,
            INDEX_USAGE,
            limit,
        );
        if !done {
            // A partial rewrite leaves the buffers inconsistent: the caller makes them anew.
            self.mesh = None;
            return false;
        }
        one.triangle_count = triangles.len() as u32;
        m.vertex_count = vertices.len();
        true
    }

    /// Uploads stroke polylines (a line list; empty removes them): the first `bold` vertices
    /// are drawn bold (strokes), the rest of medium weight (the field's arrows).
    pub fn set_lines(&mut self, lines: &[LineVertex], bold: usize) {
        self.lines = None;
        // (Within the buffer limit: lines past it are left out, whole segments.)
        let limit = self.buffer_limit();
        let most = (limit as usize / std::mem::size_of::<LineVertex>()) / 2 * 2;
        let lines = &lines[..lines.len().min(most)];
        let bold = bold.min(lines.len()) as u32;
        if lines.is_empty() {
            return;
        }
        let (d, q, f) = (&self.device, &self.queue, &self.failure);
        let data = (
            "lines",
            bytemuck::cast_slice(lines),
            wgpu::BufferUsages::VERTEX,
        );
        self.lines = make_buffer(d, q, f, data, limit).map(|b| (b, bold, lines.len() as u32));
    }

    /// Makes the stand-in of the mesh on display for fast frames when it has over
    /// [`PROXY_ABOVE`] triangles and none is made yet (from the copy of a single chunk's
    /// buffers; a mesh drawn in chunks has none).
    fn make_proxy(&mut self) {
        let limit = self.buffer_limit();
        let (d, q, f) = (&self.device, &self.queue, &self.failure);
        let Some(m) = self.mesh.as_mut() else {
            return;
        };
        if m.proxy.is_some() || m.triangle_copy.len() <= 3 * PROXY_ABOVE {
            return;
        }
        let (vertices, triangles) = proxy_of(&m.vertex_copy, &m.triangle_copy);
        if triangles.is_empty() {
            return;
        }
        let make = |label, data: &[u8], usage| make_buffer(d, q, f, (label, data, usage), limit);
        if let (Some(v), Some(t)) = (
            make(
                "proxy vertices",
                bytemuck::cast_slice(&vertices),
                VERTEX_USAGE,
            ),
            make(
                "proxy triangles",
                bytemuck::cast_slice(&triangles),
                INDEX_USAGE,
            ),
        ) {
            m.proxy = Some(Chunk {
                vertices: v,
                triangles: t,
                triangle_count: triangles.len() as u32,
                edges: None,
                edge_count: 0,
                global: Vec::new(),
            });
        }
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
        if self.fast {
            self.make_proxy();
        }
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
                // Fast frames of a large mesh draw its stand-in (without the wireframe).
                let proxy = m.proxy.as_ref().filter(|_| self.fast);
                let wireframe = wireframe && proxy.is_none();
                for c in proxy.map_or(&m.chunks[..], std::slice::from_ref) {
                    pass.set_vertex_buffer(0, c.vertices.slice(..));
                    pass.set_pipeline(&p.mesh);
                    pass.set_index_buffer(c.triangles.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..c.triangle_count, 0, 0..1);
                    if let (true, Some(e)) = (wireframe && c.edge_count > 0, &c.edges) {
                        pass.set_pipeline(&p.wire);
                        pass.set_index_buffer(e.slice(..), wgpu::IndexFormat::Uint32);
                        pass.draw_indexed(0..c.edge_count, 0, 0..1);
                    }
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

#[cfg(all(test, target_arch = "wasm32"))]
mod tests {
    use super::*;
    use wasm_bindgen::JsCast;
    use wasm_bindgen_test::wasm_bindgen_test;

    // Without this the suite is skipped (wasm-pack runs browser tests only).
    wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

    fn element<T: JsCast>(doc: &web_sys::Document, name: &str) -> T {
        doc.create_element(name)
            .expect("element")
            .dyn_into()
            .unwrap_or_else(|_| panic!("a {name}"))
    }

    /// The canvas's pixels, read back in the task that drew them.
    fn pixels(doc: &web_sys::Document, canvas: &web_sys::HtmlCanvasElement) -> Vec<u8> {
        let copy: web_sys::HtmlCanvasElement = element(doc, "canvas");
        copy.set_width(canvas.width());
        copy.set_height(canvas.height());
        let ctx: web_sys::CanvasRenderingContext2d = copy
            .get_context("2d")
            .expect("2d")
            .expect("2d context")
            .dyn_into()
            .expect("2d context type");
        ctx.draw_image_with_html_canvas_element(canvas, 0.0, 0.0)
            .expect("draw");
        let (w, h) = (canvas.width() as f64, canvas.height() as f64);
        ctx.get_image_data(0.0, 0.0, w, h)
            .expect("pixels")
            .data()
            .to_vec()
    }

    #[wasm_bindgen_test]
    async fn a_mesh_over_the_buffer_limit_is_drawn_in_chunks_as_in_one() {
        let doc = web_sys::window()
            .and_then(|w| w.document())
            .expect("document");
        let canvas: web_sys::HtmlCanvasElement = element(&doc, "canvas");
        canvas.set_width(200);
        canvas.set_height(150);
        doc.body()
            .expect("body")
            .append_child(&canvas)
            .expect("attached");
        let mut r = Renderer::new(canvas.clone(), BackendChoice::Gl)
            .await
            .expect("renderer");
        r.resize(200, 150);
        let mesh = streamform_solver::demo::bottle();
        let rm = streamform_editor::RenderMesh::new(&mesh, 40.0);
        let vertices: Vec<GpuVertex> = rm
            .positions
            .iter()
            .zip(&rm.normals)
            .map(|(&pos, &normal)| GpuVertex {
                pos,
                normal,
                uv: [0.0; 2],
                region: 0.0,
            })
            .collect();
        let mut camera = streamform_editor::OrbitCamera::default();
        let (lo, hi) = mesh.bounding_box().expect("box");
        let v = |p: [f64; 3]| glam::Vec3::from_array(p.map(|c| c as f32));
        camera.fit(v(lo), v(hi));
        let m = camera.clip_from_world(200.0 / 150.0);
        let draw = |r: &mut Renderer| {
            assert!(r.render(m, camera.eye(), false, 24.0), "drawn");
            pixels(&doc, &canvas)
        };
        r.set_mesh(&vertices, &rm.triangles, &rm.edges);
        assert_eq!(r.chunk_count(), 1);
        let one = draw(&mut r);
        // 64 KB buffers: about 1,800 vertices or 5,400 triangles each.
        r.set_buffer_cap(Some(64 << 10));
        r.set_mesh(&vertices, &rm.triangles, &rm.edges);
        let chunks = r.chunk_count();
        assert!(chunks >= 6, "{chunks} chunks");
        let many = draw(&mut r);
        let differ = one
            .chunks(4)
            .zip(many.chunks(4))
            .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 2))
            .count();
        assert!(differ * 1000 < one.len() / 4, "{differ} pixels differ");
        let background = one[..4].to_vec();
        let covered = one.chunks(4).filter(|p| p != &&background[..]).count();
        assert!(
            covered * 20 > one.len() / 4,
            "the model is drawn ({covered} pixels)"
        );
        // Moved vertices are rewritten chunk by chunk; the wireframe is drawn too.
        let moved: Vec<GpuVertex> = vertices
            .iter()
            .map(|g| GpuVertex {
                pos: [g.pos[0] + 0.01, g.pos[1], g.pos[2]],
                ..*g
            })
            .collect();
        assert!(r.set_vertices(&moved));
        assert!(!r.set_vertices_and_triangles(&moved, &rm.triangles));
        assert!(r.render(m, camera.eye(), true, 24.0));
        assert!(r.take_failure().is_none(), "no device errors");
        assert!(r.buffer_limit() <= 64 << 10);
    }
}
