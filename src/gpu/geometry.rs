//! Vertex and index buffers of one mesh, as bytes: this layer does not know what a
//! vertex holds (the program's [`VertexAttribute`](super::VertexAttribute)s say).

use super::buffer::Buffer;
use super::error::GpuError;
use super::Context;
use ash::vk;

/// A mesh on the device. Frames draw it until it is destroyed: hand it to
/// [`FrameRing::retire`](super::FrameRing::retire) while frames may be in flight.
pub(crate) struct Geometry {
    pub(crate) vertices: Buffer,
    pub(crate) indices: Buffer,
    pub(crate) index_count: u32,
    vertex_bytes: u64,
    /// The largest index (`None` without indices).
    max_index: Option<u32>,
}

impl Geometry {
    /// `indices` are little-endian `u32`s into `vertices`.
    pub(crate) fn new(ctx: &mut Context, name: &str, vertices: &[u8], indices: &[u32]) -> Result<Geometry, GpuError> {
        let vertex_buffer =
            Buffer::with_data(ctx, &format!("{name} vertices"), vertices, vk::BufferUsageFlags::VERTEX_BUFFER)?;
        let index_bytes: &[u8] = bytemuck::cast_slice(indices);
        match Buffer::with_data(ctx, &format!("{name} indices"), index_bytes, vk::BufferUsageFlags::INDEX_BUFFER) {
            Ok(index_buffer) => Ok(Geometry {
                vertices: vertex_buffer,
                indices: index_buffer,
                index_count: indices.len() as u32,
                vertex_bytes: vertices.len() as u64,
                max_index: indices.iter().copied().max(),
            }),
            Err(e) => {
                // SAFETY: the vertex buffer was just made; no command has referenced it.
                unsafe { vertex_buffer.destroy(ctx) };
                Err(e)
            }
        }
    }

    /// Whether every index names a whole vertex of `stride` bytes: a draw must not
    /// read past the vertex buffer (the device does not check).
    pub(crate) fn fits_stride(&self, stride: u32) -> bool {
        self.max_index.is_none_or(|i| (u64::from(i) + 1) * u64::from(stride) <= self.vertex_bytes)
    }

    /// Destroys both buffers.
    ///
    /// # Safety
    /// `ctx` made the geometry, and no frame that draws it is pending: each such
    /// frame's fence was waited for, or the device is idle.
    pub(crate) unsafe fn destroy(self, ctx: &mut Context) {
        // SAFETY: both buffers are this geometry's, and no frame that reads them is
        // pending (this function's contract).
        unsafe {
            self.vertices.destroy(ctx);
            self.indices.destroy(ctx);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::ContextOptions;

    #[test]
    fn indices_must_name_whole_vertices_of_the_programs_stride() {
        let mut ctx = Context::headless(&ContextOptions::default()).expect("lavapipe");
        let triangle = Geometry::new(&mut ctx, "triangle", &[0; 24], &[0, 1, 2]).unwrap();
        // 24 bytes: three 8-byte vertices, or two 12-byte ones, of which index 2 is past the end.
        assert!(triangle.fits_stride(8));
        assert!(!triangle.fits_stride(12));
        // SAFETY: made on `ctx`; no frame drew it.
        unsafe { triangle.destroy(&mut ctx) };
    }
}
