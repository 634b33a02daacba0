//! # lhvp-record — recording and replay
//!
//! One job: what the executor did, kept exactly and played back.
//!
//! - [`wire`]: the exact binary encoding of the executor's inputs, outputs
//!   and plans (every `f64` bit for bit).
//! - [`record`]: MCAP recording off the tick (a ring the tick writes into,
//!   drained by a thread of its own, chunked and flushed so that a run
//!   killed at any moment leaves a readable file), and reading a recording
//!   back, refusing what is not one.
//! - [`foxglove`]: the same run in Foxglove's schemas, in the recording
//!   beside the replay channels and, when asked, on a live WebSocket.
//! - [`replay`]: a recording fed through a fresh executor, tick by tick,
//!   bit-identical or the first difference named.

pub mod foxglove;
pub mod record;
pub mod replay;
pub mod wire;
