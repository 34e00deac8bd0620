//! The wgpu renderer (issue 5).
