//! The basis signals of the last samples a track keeps, one row a sample.
//!
//! A refit or a restart runs a fresh pass over the kept samples from a
//! past block. Its basis signals are those the track's own bank made for
//! the same samples: the bank is continuous over the flight, and a copy of
//! it taken at the block boundary and fed the same reference samples
//! computes the same IEEE operations on the same operands, so it repeats
//! them bit for bit. Keeping the rows instead of running the bank again
//! saves the refits' bank steps (about 28,000 a 55 s replay, a twentieth
//! of its instructions).
//!
//! The rows sit in a ring of `capacity` rows, reserved whole but written
//! only as they are reached, so a short flight touches only the memory of
//! the rows it has (the first writes to fresh pages are page faults; a
//! zeroed ring was also a memset of all of it).

/// Signals a row of the default basis ([`crate::estimate::iv::default_basis`]).
const DEFAULT_WIDTH: usize = 16;

/// A ring of the last `capacity` rows of `width` values.
#[derive(Debug, Clone, PartialEq)]
pub struct PhiStore {
    width: usize,
    capacity: usize,
    /// The ring's rows so far, in slot order (reserved whole at the first
    /// row, written as reached).
    data: Vec<f64>,
    /// Ring slot of the oldest row.
    head: usize,
    /// Rows held.
    len: usize,
}

impl PhiStore {
    /// An empty store for the last `capacity` rows of `width` values.
    pub fn new(width: usize, capacity: usize) -> Self {
        Self {
            width,
            capacity,
            data: Vec::new(),
            head: 0,
            len: 0,
        }
    }

    /// Rows held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True without rows.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends a row (the first `width` values of `row`; nothing when it
    /// is shorter), dropping the oldest when the ring is full.
    #[inline]
    pub fn push(&mut self, row: &[f64]) {
        let Some(row) = row.get(..self.width) else {
            return;
        };
        if self.capacity == 0 {
            return;
        }
        if self.len == self.capacity {
            self.head = self.wrap(self.head + 1);
            self.len -= 1;
        }
        let at = self.wrap(self.head + self.len) * self.width;
        self.len += 1;
        // the default basis's rows as arrays: copies of a known length,
        // in line (a call to memcpy a row cost as much as the copy)
        let fixed = <&[f64; DEFAULT_WIDTH]>::try_from(row);
        if at == self.data.len() {
            // the first time round the ring: the rows are made as reached
            if self.data.capacity() == 0 {
                self.data.reserve_exact(self.capacity * self.width);
            }
            match fixed {
                Ok(r) => self.data.extend_from_slice(r),
                Err(_) => self.data.extend_from_slice(row),
            }
        } else {
            let dst = &mut self.data[at..at + self.width];
            match (fixed, <&mut [f64; DEFAULT_WIDTH]>::try_from(&mut *dst)) {
                (Ok(r), Ok(d)) => *d = *r,
                _ => dst.copy_from_slice(row),
            }
        }
    }

    /// Row `k`, the oldest being 0; None past the rows held.
    #[inline]
    pub fn get(&self, k: usize) -> Option<&[f64]> {
        if k >= self.len {
            return None;
        }
        let at = self.wrap(self.head + k) * self.width;
        self.data.get(at..at + self.width)
    }

    /// A slot index below `2 capacity` taken into the ring.
    #[inline]
    fn wrap(&self, slot: usize) -> usize {
        if slot >= self.capacity {
            slot - self.capacity
        } else {
            slot
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GIVEN rings of three rows, of the default width and another, WHEN
    /// five rows are pushed THEN each holds the last three, oldest first,
    /// and nothing past them (a row too short is not taken); a ring of no
    /// rows holds none.
    #[test]
    fn keeps_the_last_rows_in_order() {
        for width in [2, DEFAULT_WIDTH] {
            let mut s = PhiStore::new(width, 3);
            assert!(s.is_empty());
            let row =
                |t: usize| -> Vec<f64> { (0..width + 1).map(|i| (t * 100 + i) as f64).collect() };
            for t in 0..5 {
                s.push(&row(t));
            }
            assert_eq!(s.len(), 3);
            for k in 0..3 {
                assert_eq!(s.get(k), Some(&row(k + 2)[..width]));
            }
            assert_eq!(s.get(3), None);
            s.push(&row(9)[..width - 1]);
            assert_eq!(s.get(2), Some(&row(4)[..width]));
        }
        let mut none = PhiStore::new(4, 0);
        none.push(&[1.0; 4]);
        assert!(none.is_empty());
        assert_eq!(none.get(0), None);
    }
}
