//! # lhvp-tick-alloc — the tick thread's allocator
//!
//! One job: small allocations made on the tick
//! thread are served from a pool reserved before the start, so the tick
//! never reaches the system allocator (no syscall, no lock, constant time).
//!
//! Why it exists: the executor's own code on the tick allocates nothing,
//! but iceoryx2 0.10 allocates a reference-counted shared state (an `Rc`,
//! 48 bytes) for every sample it loans, and the tick publishes a setpoint
//! every period. The pool takes those. Written by hand because what is
//! needed is narrow — a front of fixed-size blocks for one marked thread,
//! that any thread may free into, without a lock — and the allocator
//! crates of the ecosystem are general-purpose heaps (with a lock when
//! global) or arena allocators that need an API of their own.
//!
//! Install it as the binary's global allocator around the system one
//! (`static A: TickAlloc<System> = TickAlloc::new(System);`), and mark the
//! tick thread with [`mark_tick_thread`]. Allocations elsewhere, larger
//! than a block, or when the pool is empty go to the inner allocator;
//! [`TickAlloc::fallbacks`] counts the tick thread's.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout};
use std::cell::{Cell, UnsafeCell};
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

/// Bytes per block (and the largest alignment served).
pub const BLOCK: usize = 256;
/// Blocks in the pool.
pub const BLOCKS: usize = 4096;

thread_local! {
    static TICK: Cell<bool> = const { Cell::new(false) };
}

/// Allocations on the tick thread the pool could not serve, process-wide.
static FALLBACKS: AtomicU64 = AtomicU64::new(0);

/// Allocations on a marked tick thread that went to the inner allocator
/// (too large for a block, or the pool empty): 0 is the goal.
pub fn tick_fallbacks() -> u64 {
    FALLBACKS.load(Ordering::Relaxed)
}

/// Mark (or unmark) the calling thread as the tick thread: its small
/// allocations come from the pool.
pub fn mark_tick_thread(on: bool) {
    TICK.with(|t| t.set(on));
}

#[repr(C, align(256))]
struct Block([u8; BLOCK]);

/// A global allocator: a pool of [`BLOCKS`] blocks of [`BLOCK`] bytes for
/// the marked tick thread, in front of `A`.
pub struct TickAlloc<A> {
    inner: A,
    blocks: UnsafeCell<[Block; BLOCKS]>,
    /// The free-list successor of each block (index + 1, 0: none).
    next: [AtomicU32; BLOCKS],
    /// The free list's head: tag (high 32 bits, against ABA) and index + 1.
    head: AtomicU64,
    /// Blocks never handed out yet start here.
    fresh: AtomicU32,
}

// SAFETY: the blocks are handed out exclusively (one owner at a time,
// through the atomic free list), so sharing the pool between threads is
// sound; the inner allocator is `Sync` itself.
unsafe impl<A: Sync> Sync for TickAlloc<A> {}

impl<A> TickAlloc<A> {
    /// A pool in front of `inner`.
    pub const fn new(inner: A) -> Self {
        Self {
            inner,
            blocks: UnsafeCell::new([const { Block([0; BLOCK]) }; BLOCKS]),
            next: [const { AtomicU32::new(0) }; BLOCKS],
            head: AtomicU64::new(0),
            fresh: AtomicU32::new(0),
        }
    }

    fn base(&self) -> usize {
        self.blocks.get() as usize
    }

    /// The block `ptr` points into, if it is one of the pool's.
    fn index_of(&self, ptr: *mut u8) -> Option<usize> {
        let off = (ptr as usize).checked_sub(self.base())?;
        (off < BLOCK * BLOCKS).then_some(off / BLOCK)
    }

    fn pop(&self) -> Option<usize> {
        let mut h = self.head.load(Ordering::Acquire);
        loop {
            let top = (h & 0xffff_ffff) as usize;
            if top == 0 {
                break;
            }
            let next = u64::from(self.next[top - 1].load(Ordering::Relaxed));
            let new = ((h >> 32).wrapping_add(1) << 32) | next;
            match self
                .head
                .compare_exchange_weak(h, new, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return Some(top - 1),
                Err(now) => h = now,
            }
        }
        let i = self.fresh.fetch_add(1, Ordering::Relaxed) as usize;
        if i < BLOCKS {
            Some(i)
        } else {
            self.fresh.store(BLOCKS as u32, Ordering::Relaxed);
            None
        }
    }

    fn push(&self, i: usize) {
        let mut h = self.head.load(Ordering::Acquire);
        loop {
            self.next[i].store((h & 0xffff_ffff) as u32, Ordering::Relaxed);
            let new = ((h >> 32).wrapping_add(1) << 32) | (i as u64 + 1);
            match self
                .head
                .compare_exchange_weak(h, new, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return,
                Err(now) => h = now,
            }
        }
    }

    fn block_ptr(&self, i: usize) -> *mut u8 {
        (self.base() + i * BLOCK) as *mut u8
    }
}

// SAFETY: a pool block is BLOCK bytes aligned to BLOCK, handed to one owner
// at a time and only for layouts that fit it; everything else is forwarded
// unchanged to the inner allocator, and a pointer is returned to whichever
// of the two it came from (the pool's address range tells).
unsafe impl<A: GlobalAlloc> GlobalAlloc for TickAlloc<A> {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if TICK.with(|t| t.get()) {
            if layout.size() <= BLOCK
                && layout.align() <= BLOCK
                && let Some(i) = self.pop()
            {
                return self.block_ptr(i);
            }
            FALLBACKS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { self.inner.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        match self.index_of(ptr) {
            Some(i) => self.push(i),
            // SAFETY: not a pool block, so it came from the inner allocator.
            None => unsafe { self.inner.dealloc(ptr, layout) },
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if self.index_of(ptr).is_none() && !TICK.with(|t| t.get()) {
            // SAFETY: the inner allocator's own block, off the tick.
            return unsafe { self.inner.realloc(ptr, layout, new_size) };
        }
        if self.index_of(ptr).is_some() && new_size <= BLOCK {
            return ptr;
        }
        // SAFETY: `layout.align()` is valid and `new_size` was checked by
        // the caller's contract.
        let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        // SAFETY: the new block is at least `min(old, new)` bytes; the old
        // one is released to where it came from.
        unsafe {
            let new = self.alloc(new_layout);
            if !new.is_null() {
                std::ptr::copy_nonoverlapping(ptr, new, layout.size().min(new_size));
                self.dealloc(ptr, layout);
            }
            new
        }
    }
}

/// Bound what the system allocator keeps of freed memory, so a long run's
/// resident memory stays flat: glibc gives each thread that allocates an
/// arena of its own (up to 8 per core) and keeps what is freed in each, up
/// to a threshold that grows with the largest block freed. A soak's
/// patrols, each with its own worker and recorder threads, grew the
/// process from 39 to 85 MiB that way, with nothing leaking. Two arenas,
/// and freed memory above 128 KiB at the top of the heap given back, keep
/// it within half a MiB of the first patrol's (`lhvp soak`). Call once,
/// at the start, before any thread is spawned. Elsewhere than glibc, it
/// does nothing.
pub fn bound_allocator_retention() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `mallopt` only sets glibc's tunables; called before any
    // other thread exists, it races with no allocation.
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, 2);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 128 * 1024);
    }
}

/// A ring buffer of `capacity` slots whose memory is resident before the
/// tick first writes it. The system allocator maps a large block lazily:
/// each page is faulted in when first written, so a ring of 16 384 tick
/// records (16 MB) took a page fault on the tick every few ticks through
/// its first lap, and the process's resident memory climbed by the ring's
/// size over the first 33 s of a patrol (`hil`), then stayed flat. Every
/// page of its slots is written once here (not committed: the ring is
/// empty when it is returned).
pub fn resident_ring<T>(capacity: usize) -> (rtrb::Producer<T>, rtrb::Consumer<T>) {
    let (mut tx, rx) = rtrb::RingBuffer::new(capacity);
    if let Ok(mut chunk) = tx.write_chunk_uninit(capacity) {
        let (a, b) = chunk.as_mut_slices();
        touch_pages(a);
        touch_pages(b);
        // Dropped without `commit`: no slot holds an item.
    }
    (tx, rx)
}

/// Write a byte into every page of `slots`, so each is resident. Volatile:
/// a plain zeroing of fresh memory is folded by the compiler into
/// `calloc`, which writes nothing to freshly mapped pages.
fn touch_pages<T>(slots: &mut [std::mem::MaybeUninit<T>]) {
    let bytes = std::mem::size_of_val(slots);
    let base = slots.as_mut_ptr().cast::<u8>();
    let page = rustix::param::page_size();
    // A byte a page from the first, and the last (the slice need not start
    // on a page).
    for off in (0..bytes).step_by(page).chain(bytes.checked_sub(1)) {
        // SAFETY: `off < bytes`, inside the slice; a byte written into
        // uninitialised memory that no one reads as a `T`.
        unsafe { base.add(off).write_volatile(0) };
    }
}

/// An empty vector with room for `capacity` items, resident now (see
/// [`resident_ring`]): pushing up to `capacity` items later takes no page
/// fault and no allocation, and resident memory does not climb as it fills.
pub fn resident_vec<T>(capacity: usize) -> Vec<T> {
    let mut v = Vec::with_capacity(capacity);
    touch_pages(v.spare_capacity_mut());
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::alloc::System;

    #[test]
    fn the_pool_serves_the_tick_thread_takes_frees_from_any_thread_and_falls_back_when_empty() {
        static POOL: TickAlloc<System> = TickAlloc::new(System);
        let small = Layout::from_size_align(48, 8).unwrap_or_else(|e| panic!("{e}"));
        let large = Layout::from_size_align(BLOCK + 1, 8).unwrap_or_else(|e| panic!("{e}"));
        mark_tick_thread(true);
        let before = tick_fallbacks();
        // SAFETY: layouts are valid; every pointer is freed once, with its
        // layout.
        unsafe {
            let a = POOL.alloc(small);
            assert!(POOL.index_of(a).is_some(), "from the pool");
            let big = POOL.alloc(large);
            assert!(POOL.index_of(big).is_none(), "too large: the system's");
            assert_eq!(tick_fallbacks(), before + 1);
            POOL.dealloc(big, large);
            // Freed on another thread, reused here.
            let addr = a as usize;
            std::thread::spawn(move || POOL.dealloc(addr as *mut u8, small))
                .join()
                .unwrap_or_else(|_| panic!("free thread"));
            let b = POOL.alloc(small);
            assert_eq!(b as usize, addr, "the freed block is reused");
            // Every block out: the next comes from the system.
            let mut out = vec![b];
            mark_tick_thread(false);
            out.reserve(BLOCKS);
            mark_tick_thread(true);
            for _ in 1..BLOCKS {
                out.push(POOL.alloc(small));
            }
            assert!(out.iter().all(|p| POOL.index_of(*p).is_some()));
            let extra = POOL.alloc(small);
            assert!(POOL.index_of(extra).is_none());
            POOL.dealloc(extra, small);
            for p in out.drain(..) {
                POOL.dealloc(p, small);
            }
            mark_tick_thread(false);
            // Off the tick: never the pool.
            let c = POOL.alloc(small);
            assert!(POOL.index_of(c).is_none());
            POOL.dealloc(c, small);
        }
    }

    /// Pages of `len` bytes at `ptr` that are resident (mincore), of all.
    fn resident_pages(ptr: *const u8, len: usize) -> (usize, usize) {
        let page = rustix::param::page_size();
        let start = (ptr as usize) & !(page - 1);
        let end = (ptr as usize + len).div_ceil(page) * page;
        let mut vec = vec![0u8; (end - start) / page];
        // SAFETY: the range covers memory this process has mapped (the
        // buffer, rounded out to its pages); `vec` has a byte per page.
        let r = unsafe { libc::mincore(start as *mut libc::c_void, end - start, vec.as_mut_ptr()) };
        assert_eq!(r, 0, "mincore: {}", std::io::Error::last_os_error());
        (vec.iter().filter(|b| **b & 1 == 1).count(), vec.len())
    }

    /// Of a ring's slots, where they start and how many bytes.
    fn ring_memory(tx: &mut rtrb::Producer<[u8; 1000]>, cap: usize) -> (*const u8, usize) {
        let mut chunk = tx.write_chunk_uninit(cap).unwrap_or_else(|e| panic!("{e}"));
        let (a, _) = chunk.as_mut_slices();
        (a.as_ptr().cast(), std::mem::size_of_val(a))
    }

    /// The rings and vectors the tick writes into are resident before the
    /// start: a page fault on the tick every few ticks for the first 33 s,
    /// and resident memory that climbed by 16 MB over a patrol's first lap,
    /// were what a plain ring of tick records gave (`hil --laps 3`: 32.5 to
    /// 50 MB). The plain ones are the control: lazily mapped, mostly not
    /// resident.
    #[test]
    fn the_tick_rings_and_buffers_are_resident_before_they_are_written() {
        let cap = 16_384;
        let (mut tx, _rx) = resident_ring::<[u8; 1000]>(cap);
        let (ptr, len) = ring_memory(&mut tx, cap);
        let (resident, pages) = resident_pages(ptr, len);
        assert_eq!(
            resident, pages,
            "resident_ring: {resident} of {pages} pages"
        );
        let (mut plain, _prx) = rtrb::RingBuffer::<[u8; 1000]>::new(cap);
        let (ptr, len) = ring_memory(&mut plain, cap);
        let (resident, pages) = resident_pages(ptr, len);
        assert!(
            resident * 2 < pages,
            "a plain ring: {resident} of {pages} pages"
        );

        let v: Vec<[u8; 1000]> = resident_vec(cap);
        assert!(v.is_empty() && v.capacity() >= cap);
        let (resident, pages) = resident_pages(v.as_ptr().cast(), cap * 1000);
        assert_eq!(resident, pages, "resident_vec: {resident} of {pages} pages");
        let plain: Vec<[u8; 1000]> = Vec::with_capacity(cap);
        let (resident, pages) = resident_pages(plain.as_ptr().cast(), cap * 1000);
        assert!(
            resident * 2 < pages,
            "a plain vector: {resident} of {pages} pages"
        );
        // Nothing was committed: the ring is empty.
        assert_eq!(tx.slots(), cap);
    }
}
