//! Records counted per MAVLink message id, shared by the tlog reader and
//! the daemon's status file, so that both count frames as pymavlink does
//! and say so in one [`RecordStats`].

use crate::logs::RecordStats;

/// Records read per message id, with the id's name: counted by id (a
/// table for the ids below 256), the by-name map of [`RecordStats`] built
/// only when the counters are asked for (looking the name up in it for
/// every record was 2.5 % of a replay).
#[derive(Debug, Clone, Default)]
pub struct IdCounts {
    /// For ids below 256: 1 + the index in `seen`, 0 when not seen.
    slot: Vec<u16>,
    /// Id, name and records, in the order first seen.
    seen: Vec<(u32, &'static str, u64)>,
}

impl IdCounts {
    /// One record of message `id`, named `name`.
    pub fn count(&mut self, id: u32, name: &'static str) {
        if self.slot.is_empty() {
            self.slot = vec![0; 256];
        }
        let i = match self.slot.get(id as usize) {
            Some(&s) if s > 0 => usize::from(s) - 1,
            _ => match self.seen.iter().position(|e| e.0 == id) {
                Some(i) => i,
                None => {
                    self.seen.push((id, name, 0));
                    let i = self.seen.len() - 1;
                    if let (Some(s), Ok(k)) = (self.slot.get_mut(id as usize), u16::try_from(i + 1))
                    {
                        *s = k;
                    }
                    i
                }
            },
        };
        self.seen[i].2 += 1;
    }

    /// Records counted, of every id.
    pub fn total(&self) -> u64 {
        self.seen.iter().map(|e| e.2).sum()
    }

    /// Adds the counts to `stats` (its records read and per type).
    pub fn add_to(&self, stats: &mut RecordStats) {
        for &(_, name, n) in &self.seen {
            stats.read += n;
            *stats.by_type.entry(name.to_string()).or_default() += n;
        }
    }
}
