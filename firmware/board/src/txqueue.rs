//! The frames waiting for the USB port.  A pass's frames go in whole or not at all,
//! so a host that reads slowly loses whole frames (counted), never half of one,
//! which would cost it the next frame too while its decoder resynchronises.

pub struct TxQueue<const N: usize> {
    bytes: [u8; N],
    start: usize,
    len: usize,
    /// Passes whose frames did not fit.
    pub dropped_passes: u32,
}

impl<const N: usize> TxQueue<N> {
    pub const fn new() -> Self {
        Self { bytes: [0; N], start: 0, len: 0, dropped_passes: 0 }
    }

    /// Queues all of `frames`, or nothing when they do not fit (false).
    pub fn push_all(&mut self, frames: &[u8]) -> bool {
        if frames.len() > N - self.len {
            self.dropped_passes = self.dropped_passes.wrapping_add(1);
            return false;
        }
        for &b in frames {
            self.bytes[(self.start + self.len) % N] = b;
            self.len += 1;
        }
        true
    }

    /// The queued bytes up to the ring's end (the caller writes them and calls consume).
    pub fn head(&self) -> &[u8] {
        let end = (self.start + self.len).min(N);
        &self.bytes[self.start..end]
    }

    pub fn consume(&mut self, n: usize) {
        let n = n.min(self.len);
        self.start = (self.start + n) % N;
        self.len -= n;
    }
}
