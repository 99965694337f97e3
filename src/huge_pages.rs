//! The binary's allocator: glibc's, but blocks of [`THRESHOLD`] and more are mapped
//! on their own, 2 MiB-aligned, with transparent huge pages asked for
//! (`madvise(MADV_HUGEPAGE)`), and unmapped when freed.
//!
//! Why: a `compare` of the default 512² scene allocates some 80 MB of images, maps
//! and encoders, most of it blocks of megabytes that glibc maps afresh and gives back.
//! Each 4 KiB page of them costs a page fault when first written (fault, zero, charge
//! to the cgroup): 21,500 faults, a quarter of the run's CPU. With 2 MiB pages a block
//! faults once every 512 of those pages. A freed block is unmapped, but for the last
//! few of at most [`CACHE_BYTES`] together, kept for the next block of the same size
//! (a render job's frame buffers, which would otherwise be mapped and faulted in
//! afresh every frame); so a long `serve` gives its memory back as it did (its RSS
//! test holds it to 8 MB over 1,000 requests). A block's mapping is its size in
//! base pages, starting on a 2 MiB boundary: its whole 2 MiB stretches get huge
//! pages, its last partial one base pages, so no more becomes resident than is
//! written (the cost is up to 2 MiB of address space a block, mapped and trimmed).
//! Where the kernel has transparent huge pages off, or none free, the mapping is
//! ordinary pages: the same as glibc's own large blocks. A failed mapping is a
//! failed allocation (glibc would try its heap instead).
//!
//! Linux only (elsewhere this is glibc's, or the platform's, allocator unchanged).

use std::alloc::{GlobalAlloc, Layout, System};

/// Blocks this large and larger are mapped with huge pages: one huge page.
pub const THRESHOLD: usize = HUGE_PAGE;

/// The x86-64 and AArch64 (4 KiB base pages) transparent huge page.
const HUGE_PAGE: usize = 2 << 20;

/// The most bytes of freed huge blocks kept for reuse.
pub const CACHE_BYTES: usize = 16 << 20;

/// See the module notes.
pub struct HugePageAlloc;

/// Freed huge blocks kept for reuse: `(address, length)`, length 0 for an empty slot.
static CACHE: std::sync::Mutex<[(usize, usize); 4]> = std::sync::Mutex::new([(0, 0); 4]);

fn cache() -> std::sync::MutexGuard<'static, [(usize, usize); 4]> {
    // Nothing panics while holding it, and its slots are valid at every step anyway.
    CACHE.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// A kept block of exactly `len` bytes, taken out of the cache, or null.
fn take_cached(len: usize) -> *mut u8 {
    let mut cache = cache();
    match cache.iter_mut().find(|(_, l)| *l == len) {
        Some(slot) => std::mem::take(slot).0 as *mut u8,
        None => std::ptr::null_mut(),
    }
}

/// Keeps the block at `ptr` of `len` bytes if there is room, else unmaps it.
///
/// # Safety
/// `ptr` is a huge block of `len` bytes from [`map`], freed (used by nothing).
unsafe fn release(ptr: *mut u8, len: usize) {
    {
        let mut cache = cache();
        let kept: usize = cache.iter().map(|(_, l)| l).sum();
        if kept + len <= CACHE_BYTES {
            if let Some(slot) = cache.iter_mut().find(|(_, l)| *l == 0) {
                *slot = (ptr as usize, len);
                return;
            }
        }
    }
    // SAFETY: the caller's contract: a mapping of `len` bytes at `ptr`, unused.
    unsafe { libc::munmap(ptr.cast(), len) };
}

/// A huge block of `len` bytes: a kept one, or a fresh mapping (zeroed).
fn huge(len: usize, zeroed: bool) -> *mut u8 {
    let kept = take_cached(len);
    if kept.is_null() {
        return map(len);
    }
    if zeroed {
        // SAFETY: the kept block is `len` bytes, ours alone now.
        unsafe { std::ptr::write_bytes(kept, 0, len) };
    }
    kept
}

/// `size` rounded up to whole base pages: a block's mapping. It starts on a huge-page
/// boundary, so the kernel backs its whole 2 MiB stretches with huge pages and its
/// partial last one with base pages (a huge page is only ever used where the mapping
/// holds all of it): no more becomes resident than is written.
fn rounded(size: usize) -> usize {
    size.div_ceil(BASE_PAGE) * BASE_PAGE
}

/// The base page (x86-64, AArch64 with 4 KiB pages).
const BASE_PAGE: usize = 4 << 10;

fn is_huge(layout: &Layout) -> bool {
    cfg!(target_os = "linux") && layout.size() >= THRESHOLD && layout.align() <= HUGE_PAGE
}

/// `len` bytes (whole base pages) of fresh zeroed memory at a huge-page boundary, or
/// null.
#[cfg(target_os = "linux")]
fn map(len: usize) -> *mut u8 {
    // Over-map by one huge page, then unmap what lies before the first boundary and
    // after `len` bytes from it.
    let Some(span) = len.checked_add(HUGE_PAGE) else { return std::ptr::null_mut() };
    // SAFETY: an anonymous private mapping of `span` bytes anywhere: no memory of
    // ours is touched; a failure is MAP_FAILED, checked.
    let base = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            span,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
            -1,
            0,
        )
    };
    if base == libc::MAP_FAILED {
        return std::ptr::null_mut();
    }
    let start = (base as usize).next_multiple_of(HUGE_PAGE);
    let (head, tail) = (start - base as usize, span - len - (start - base as usize));
    // SAFETY: the head `[base, start)` and the tail `[start + len, base + span)` lie
    // inside the mapping just made, which nothing else uses yet; `madvise` only
    // advises on `[start, start + len)`, part of it.
    unsafe {
        if head > 0 {
            libc::munmap(base, head);
        }
        if tail > 0 {
            libc::munmap((start + len) as *mut libc::c_void, tail);
        }
        libc::madvise(start as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
    }
    start as *mut u8
}

#[cfg(not(target_os = "linux"))]
fn map(_len: usize) -> *mut u8 {
    unreachable!("is_huge is false off Linux")
}

// SAFETY: small blocks are System's; a huge block (`is_huge` of its layout, which the
// caller passes unchanged to dealloc and realloc, so both sides agree) is a mapping
// of `rounded(size)` bytes aligned to 2 MiB (so to any `align <= 2 MiB`), its own
// until freed, then kept in the cache (handed out again only once taken out of it,
// under its lock) or unmapped.
unsafe impl GlobalAlloc for HugePageAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if is_huge(&layout) {
            huge(rounded(layout.size()), false)
        } else {
            // SAFETY: the caller's layout, non-zero-sized (GlobalAlloc's contract).
            unsafe { System.alloc(layout) }
        }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if is_huge(&layout) {
            huge(rounded(layout.size()), true)
        } else {
            // SAFETY: as in `alloc`.
            unsafe { System.alloc_zeroed(layout) }
        }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if is_huge(&layout) {
            // SAFETY: `ptr` is this allocator's block of `layout` (the caller's
            // contract), so a mapping of `rounded(layout.size())` bytes at `ptr`,
            // freed now.
            unsafe { release(ptr, rounded(layout.size())) };
        } else {
            // SAFETY: a System block of `layout` (the caller's contract).
            unsafe { System.dealloc(ptr, layout) }
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller's contract: `layout.align()` is a power of two and
        // `new_size`, rounded to it, does not overflow isize.
        let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        match (is_huge(&layout), is_huge(&new_layout)) {
            // SAFETY: a System block of `layout` (the caller's contract), staying one.
            (false, false) => unsafe { System.realloc(ptr, layout, new_size) },
            (true, true) if rounded(new_size) == rounded(layout.size()) => ptr,
            _ => {
                // SAFETY: `new_layout` is non-zero-sized (it is at least as large as
                // one of the two thresholds or the old block) and valid (above).
                let new = unsafe { self.alloc(new_layout) };
                if !new.is_null() {
                    // SAFETY: both blocks are live, distinct, and at least this long;
                    // the old one is freed once, with its own layout.
                    unsafe {
                        std::ptr::copy_nonoverlapping(ptr, new, layout.size().min(new_size));
                        self.dealloc(ptr, layout);
                    }
                }
                new
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cache is the process's: these tests take turns, each starting with it empty.
    fn alone() -> std::sync::MutexGuard<'static, ()> {
        static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let turn = TURN.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        for slot in cache().iter_mut() {
            let (ptr, len) = std::mem::take(slot);
            if len > 0 {
                // SAFETY: a kept block, mapped by `map`, used by nothing.
                unsafe { libc::munmap(ptr as *mut libc::c_void, len) };
            }
        }
        turn
    }

    #[test]
    fn huge_blocks_are_aligned_zeroed_and_keep_their_bytes_through_realloc() {
        let _alone = alone();
        let a = HugePageAlloc;
        let small = Layout::from_size_align(100, 8).unwrap();
        let big = Layout::from_size_align(THRESHOLD + 5, 64).unwrap();
        // SAFETY: each block is used within its size and freed once, with the layout
        // (or the size realloc gave it) it has.
        unsafe {
            let p = a.alloc_zeroed(big);
            assert!(!p.is_null());
            assert_eq!(p as usize % HUGE_PAGE, 0, "huge blocks start on a huge page");
            assert!(std::slice::from_raw_parts(p, big.size()).iter().all(|&b| b == 0));
            *p.add(big.size() - 1) = 7;
            // Grown within its huge pages: the same block.
            assert_eq!(a.realloc(p, big, big.size() + 1000), p);
            let grown = Layout::from_size_align(big.size() + 1000, 64).unwrap();
            // Shrunk below the threshold: a System block with the first bytes.
            *p = 42;
            let q = a.realloc(p, grown, small.size());
            assert_eq!(*q, 42);
            // Grown from a small block into a huge one, then past its huge pages.
            let r = a.realloc(q, small, THRESHOLD);
            assert_eq!((*r, r as usize % HUGE_PAGE), (42, 0));
            *r.add(THRESHOLD - 1) = 9;
            let s = a.realloc(r, Layout::from_size_align(THRESHOLD, 64).unwrap(), 3 * THRESHOLD);
            assert_eq!((*s, *s.add(THRESHOLD - 1)), (42, 9));
            a.dealloc(s, Layout::from_size_align(3 * THRESHOLD, 64).unwrap());
        }
    }

    #[test]
    fn a_freed_huge_block_is_handed_out_again_for_the_same_size_and_zeroed_when_asked() {
        let _alone = alone();
        let a = HugePageAlloc;
        let layout = Layout::from_size_align(5 * HUGE_PAGE + 3, 8).unwrap();
        // SAFETY: as above.
        unsafe {
            let p = a.alloc(layout);
            *p.add(17) = 5;
            a.dealloc(p, layout);
            assert_eq!(cache().iter().filter(|&&(at, _)| at == p as usize).count(), 1, "kept");
            let q = a.alloc_zeroed(layout);
            assert_eq!(q, p, "kept and reused");
            assert_eq!(*q.add(17), 0, "zeroed when alloc_zeroed reuses it");
            let other = a.alloc(layout);
            assert_ne!(other, q, "a block is handed out once");
            a.dealloc(q, layout);
            a.dealloc(other, layout);
        }
    }
}
