//! A sliding window over a byte stream: what every log reader frames
//! records from, in constant memory, with the stream's absolute offset.

use std::io::{self, Read};

const CHUNK: usize = 64 * 1024;

/// Buffered bytes of `R` not yet consumed: `buf[start..end]`.
///
/// The buffer is allocated (and zeroed) once, as large as the largest
/// `fill` asks for allows; the source reads into its free tail, and only
/// when that is short are the few bytes not yet consumed moved to the
/// front. (Moving everything past the first chunk and zeroing each chunk
/// before the read were 2.5 % of a tlog replay.)
pub struct Window<R> {
    inner: R,
    buf: Vec<u8>,
    start: usize,
    end: usize,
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
            buf: Vec::new(),
            start: 0,
            end: 0,
            eof: false,
            bytes: 0,
            offset: 0,
        }
    }

    /// Reads until `need` bytes are buffered or the stream ends.
    pub fn fill(&mut self, need: usize) -> io::Result<()> {
        if self.end - self.start >= need || self.eof {
            return Ok(());
        }
        // room for the bytes asked for and a chunk to read into besides
        let size = 2 * (CHUNK + need);
        if self.buf.len() < size {
            self.buf.resize(size, 0);
        }
        // move what is left to the front when the tail is short (what is
        // left is less than `need` bytes)
        if self.buf.len() - self.end < CHUNK || self.buf.len() - self.start < need {
            self.buf.copy_within(self.start..self.end, 0);
            self.end -= self.start;
            self.start = 0;
        }
        while self.end - self.start < need && !self.eof {
            let stop = self.buf.len().min(self.end + CHUNK);
            match self.inner.read(&mut self.buf[self.end..stop]) {
                Ok(0) => self.eof = true,
                Ok(n) => {
                    self.end += n;
                    self.bytes += n as u64;
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }

    /// The buffered bytes.
    pub fn data(&self) -> &[u8] {
        &self.buf[self.start..self.end]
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
        let n = n.min(self.end - self.start);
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
