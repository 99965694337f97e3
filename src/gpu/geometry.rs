//! Vertex and index buffers of one mesh, as bytes: this layer does not know what a
//! vertex holds (the program's [`VertexAttribute`](super::VertexAttribute)s say).

use super::buffer::Buffer;
use super::error::GpuError;
use super::Context;
use ash::vk;

pub struct Geometry {
    pub(crate) vertices: Buffer,
    pub(crate) indices: Buffer,
    pub(crate) index_count: u32,
}

impl Geometry {
    /// `indices` are little-endian `u32`s into `vertices`.
    pub fn new(ctx: &mut Context, name: &str, vertices: &[u8], indices: &[u32]) -> Result<Geometry, GpuError> {
        let vertex_buffer =
            Buffer::with_data(ctx, &format!("{name} vertices"), vertices, vk::BufferUsageFlags::VERTEX_BUFFER)?;
        let index_bytes: &[u8] = bytemuck::cast_slice(indices);
        match Buffer::with_data(ctx, &format!("{name} indices"), index_bytes, vk::BufferUsageFlags::INDEX_BUFFER) {
            Ok(index_buffer) => {
                Ok(Geometry { vertices: vertex_buffer, indices: index_buffer, index_count: indices.len() as u32 })
            }
            Err(e) => {
                vertex_buffer.destroy(ctx);
                Err(e)
            }
        }
    }

    /// Destroys both buffers; the device must be done with them (see
    /// [`FrameRing::retire`](super::FrameRing::retire) for geometry frames in flight
    /// may still use).
    pub fn destroy(self, ctx: &mut Context) {
        self.vertices.destroy(ctx);
        self.indices.destroy(ctx);
    }
}
