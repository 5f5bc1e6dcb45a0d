//! The loop's side of the log queue allocates nothing: a counting global allocator (this
//! crate's unit tests only) watches the copy and the push of every tick and event.
#![allow(clippy::unwrap_used)]

use crate::log_queue::tests::record;
use crate::log_queue::{queue, Shared, LOG_QUEUE_ENTRIES};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // Per thread, so tests running in parallel do not count each other's allocations.
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn count_one() {
    if ARMED.with(Cell::get) {
        COUNT.with(|c| c.set(c.get() + 1));
    }
}

// SAFETY: defers to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn queueing_ticks_and_events_does_not_allocate() {
    let shared = Shared::default();
    let (mut sink, mut consumer) = queue(LOG_QUEUE_ENTRIES, &shared);
    let records: Vec<_> = (0..3000).map(record).collect();
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    for (k, rec) in records.iter().enumerate() {
        sink.push_tick(rec).unwrap();
        if k % 100 == 0 {
            sink.push_event(rec.tick.t_ns, "plant fault: …; halting")
                .unwrap();
        }
        if k == 2499 {
            while consumer.pop().is_ok() {} // the writer's side, after the ring filled
        }
    }
    ARMED.with(|a| a.set(false));
    assert_eq!(COUNT.with(Cell::get), 0);
    assert!(
        shared.dropped() > 0,
        "the full ring's drops are counted without allocating"
    );
}
