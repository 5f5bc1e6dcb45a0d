//! The loop's side of the log queue allocates nothing: a counting global allocator (this
//! crate's unit tests only) watches the copy and the push of every tick and event.
#![allow(clippy::unwrap_used)]

use crate::log_queue::tests::record;
use crate::log_queue::{queue, Shared, LOG_QUEUE_ENTRIES};
use fgil_core::testing::{allocations, CountingAlloc};

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

#[test]
fn queueing_ticks_and_events_does_not_allocate() {
    let shared = Shared::default();
    let (mut sink, mut consumer) = queue(LOG_QUEUE_ENTRIES, &shared);
    let records: Vec<_> = (0..3000).map(record).collect();
    let n = allocations(|| {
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
    });
    assert_eq!(n, 0);
    assert!(
        shared.dropped() > 0,
        "the full ring's drops are counted without allocating"
    );
}
