//! `RenderError`: everything that can go wrong between a scene and its pixels.

/// What the renderer could not do, naming the layer, point, node, edge or GPU step at fault.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No graphics adapter on any enabled backend.
    #[error(
        "no graphics adapter found (backends tried: {backends}). Install a Vulkan driver: on Debian or \
         Ubuntu `sudo apt-get install mesa-vulkan-drivers` gives lavapipe (Vulkan on the CPU, no GPU \
         needed); or pick another backend with WGPU_BACKEND (e.g. WGPU_BACKEND=vulkan, WGPU_BACKEND=gl)"
    )]
    NoAdapter { backends: String },
    /// `WGPU_ADAPTER_NAME` names no adapter.
    #[error("WGPU_ADAPTER_NAME={wanted:?} matches no adapter; available: {available}")]
    AdapterNotFound { wanted: String, available: String },
    /// The adapter refused the device (limits of WebGL2 plus the adapter's texture size).
    #[error("the graphics adapter '{adapter}' refused a device: {reason}")]
    RequestDevice { adapter: String, reason: String },
    /// A GPU operation failed validation or ran out of memory.
    #[error("GPU error while {step}: {reason}")]
    Gpu { step: &'static str, reason: String },
    /// Reading the rendered image back failed.
    #[error("reading the image back from the GPU failed: {0}")]
    Readback(String),
    /// The requested image is empty or larger than the adapter allows.
    #[error(
        "image size {width}x{height} is not possible: both sides must be 1..={max} on this adapter"
    )]
    ImageSize { width: u32, height: u32, max: u32 },
    /// A point of a layer is NaN or infinite.
    #[error("point layer '{layer}': point {index} has a non-finite coordinate {value:?}")]
    NonFinitePoint {
        layer: String,
        index: usize,
        value: [f64; 3],
    },
    /// Per-point data (beliefs, normals) does not match the number of points.
    #[error("point layer '{layer}': {what} has {got} entries for {expected} points")]
    LengthMismatch {
        layer: String,
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// A belief outside `[0, 1]` or NaN.
    #[error(
        "point layer '{layer}': belief of point {index} is {value}, not a probability in [0, 1]"
    )]
    BeliefOutOfRange {
        layer: String,
        index: usize,
        value: f64,
    },
    /// A point size that is not a positive finite number.
    #[error("point layer '{layer}': point size {value} is not a positive number")]
    PointSize { layer: String, value: f32 },
    /// A graph node with a non-finite position or entropy.
    #[error("graph node {node} ('{label}'): {what}")]
    BadNode {
        node: usize,
        label: String,
        what: String,
    },
    /// An edge, the current region or a planned step names a node that does not exist.
    #[error("graph {what} names region {node}, but the graph has {len} regions (0..{len})")]
    NodeOutOfRange {
        what: String,
        node: usize,
        len: usize,
    },
    /// A transition probability outside `[0, 1]` or NaN.
    #[error("graph edge {from} -> {to}: probability {value} is not in [0, 1]")]
    ProbabilityOutOfRange { from: usize, to: usize, value: f64 },
    /// The camera cannot be built (eye on the target, bad field of view, non-finite numbers).
    #[error("camera: {0}")]
    Camera(String),
    /// A style setting out of its range.
    #[error("style: {0}")]
    Style(String),
    /// A belief PLY or region file could not be read (the message names the file and place).
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
    /// A region graph file was rejected.
    #[error("{file}: {source}")]
    Graph {
        file: String,
        source: crate::sequencer::GraphError,
    },
    /// An input file or option does not fit the others (chain size, plan, region names).
    #[error("{file}: {reason}")]
    Input { file: String, reason: String },
    /// Encoding the PNG failed.
    #[error("PNG encoding failed: {0}")]
    Png(String),
}
