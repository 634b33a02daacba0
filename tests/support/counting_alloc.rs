//! A global allocator for tests that counts, on the threads that ask it to,
//! every call that reaches it (alloc, dealloc, realloc) and forwards each
//! unchanged to the system allocator.
// A global allocator needs `unsafe impl GlobalAlloc`.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Counts while [`counting`] is on for the calling thread.
pub struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

/// Turn counting on or off for the calling thread.
pub fn counting(on: bool) {
    COUNTING.with(|c| c.set(on));
}

/// The calling thread's count so far.
pub fn count() -> u64 {
    COUNT.with(|n| n.get())
}

/// Reset the calling thread's count.
pub fn reset() {
    COUNT.with(|n| n.set(0));
}

fn tally() {
    if COUNTING.with(|c| c.get()) {
        COUNT.with(|n| n.set(n.get() + 1));
    }
}

// SAFETY: every call is forwarded unchanged to `System`; the thread-locals
// are const-initialized `Cell`s without destructors, so touching them never
// allocates or re-enters the allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        tally();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        tally();
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        tally();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}
