//! A sliding window over a byte stream: what every log reader frames
//! records from, in constant memory, with the stream's absolute offset.

use std::io::{self, Read};

const CHUNK: usize = 64 * 1024;

/// Buffered bytes of `R` not yet consumed.
pub struct Window<R> {
    inner: R,
    buf: Vec<u8>,
    start: usize,
    eof: bool,
    /// Bytes read from the source.
    pub bytes: u64,
    /// Offset in the stream of the first unconsumed byte.
    pub offset: u64,
}

impl<R: Read> Window<R> {
    /// A window over `inner`.
    pub fn new(inner: R) -> Self {
        Self {
            inner,
            buf: Vec::with_capacity(2 * CHUNK),
            start: 0,
            eof: false,
            bytes: 0,
            offset: 0,
        }
    }

    /// Reads until `need` bytes are buffered or the stream ends.
    pub fn fill(&mut self, need: usize) -> io::Result<()> {
        if self.start > CHUNK {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        while self.buf.len() - self.start < need && !self.eof {
            let old = self.buf.len();
            let grow = CHUNK.max(need - (old - self.start));
            self.buf.resize(old + grow, 0);
            match self.inner.read(&mut self.buf[old..]) {
                Ok(0) => {
                    self.buf.truncate(old);
                    self.eof = true;
                }
                Ok(n) => {
                    self.buf.truncate(old + n);
                    self.bytes += n as u64;
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => self.buf.truncate(old),
                Err(e) => {
                    self.buf.truncate(old);
                    return Err(e);
                }
            }
        }
        Ok(())
    }

    /// The buffered bytes.
    pub fn data(&self) -> &[u8] {
        &self.buf[self.start..]
    }

    /// The stream has ended (what is buffered is all there is).
    pub fn at_eof(&self) -> bool {
        self.eof
    }

    /// The last `n` bytes consumed, while no fill has come since.
    pub fn prev(&self, n: usize) -> &[u8] {
        &self.buf[self.start.saturating_sub(n)..self.start]
    }

    /// Moves past `n` buffered bytes.
    pub fn consume(&mut self, n: usize) {
        let n = n.min(self.buf.len() - self.start);
        self.start += n;
        self.offset += n as u64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_fills_consumes_and_tracks_the_offset() {
        let data: Vec<u8> = (0..200_000u32).map(|i| i as u8).collect();
        let mut w = Window::new(&data[..]);
        w.fill(10).unwrap();
        assert!(w.data().len() >= 10);
        // only what is buffered can be consumed
        w.consume(100_000);
        assert_eq!(w.offset, w.bytes);
        w.fill(100_000 - w.offset as usize).unwrap();
        w.consume(100_000 - w.offset as usize);
        w.fill(150_000).unwrap();
        assert_eq!(w.data().len(), 100_000);
        assert!(w.at_eof());
        assert_eq!(w.offset, 100_000);
        assert_eq!(w.data()[0], (100_000u32 % 256) as u8);
        w.consume(usize::MAX);
        assert!(w.data().is_empty());
        assert_eq!(w.bytes, 200_000);
    }
}
