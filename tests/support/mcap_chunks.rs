//! The chunks of an MCAP file, found by the tests' own walk of its
//! top-level records (opcode, u64 length, body), not by the `mcap` crate
//! that lhvp reads and writes with.

// Each test binary uses what it needs of it.
#![allow(dead_code)]

/// One chunk: where its record starts (the opcode), where its records
/// start and how many bytes of them it declares (as stored: compressed,
/// if it is).
#[derive(Clone, Copy, Debug)]
pub struct Chunk {
    pub at: usize,
    pub records_at: usize,
    pub records_len: usize,
    pub compressed: bool,
}

fn u64_at(b: &[u8], i: usize) -> u64 {
    u64::from_le_bytes(b[i..i + 8].try_into().unwrap_or([0; 8]))
}

/// Every chunk of `mcap`, in order.
pub fn chunks(mcap: &[u8]) -> Vec<Chunk> {
    let mut at = 8; // the magic
    let mut out = Vec::new();
    while at + 9 <= mcap.len() {
        if mcap[at] == 0x06 {
            // Start and end times, uncompressed size, CRC, compression, records.
            let header = at + 9;
            let cl =
                u32::from_le_bytes(mcap[header + 28..header + 32].try_into().unwrap_or([0; 4]));
            let records_at = header + 32 + cl as usize + 8;
            out.push(Chunk {
                at,
                records_at,
                records_len: u64_at(mcap, records_at - 8) as usize,
                compressed: cl != 0,
            });
        }
        at += 9 + u64_at(mcap, at + 1) as usize;
    }
    out
}

/// `mcap` as a writer killed inside its last chunk leaves it: the chunk's
/// header with the placeholders the MCAP writer puts there until the chunk
/// is closed (record length, uncompressed size, CRC and records length all
/// ones), and the file cut a third of the way into its records (mid-record
/// for any recording of more than a few).
pub fn killed_inside_last_chunk(mcap: &[u8]) -> Vec<u8> {
    let c = *chunks(mcap).last().unwrap_or_else(|| panic!("no chunk"));
    let mut out = mcap.to_vec();
    out[c.at + 1..c.at + 9].fill(0xff);
    out[c.at + 9 + 16..c.at + 9 + 28].fill(0xff);
    out[c.records_at - 8..c.records_at].fill(0xff);
    out.truncate(c.records_at + c.records_len / 3);
    out
}

/// `mcap` as a writer killed between two chunks leaves it: every record up
/// to the start of its last chunk, whole, and no footer.
pub fn killed_between_chunks(mcap: &[u8]) -> Vec<u8> {
    let c = *chunks(mcap).last().unwrap_or_else(|| panic!("no chunk"));
    mcap[..c.at].to_vec()
}
