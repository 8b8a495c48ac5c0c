//! DataFlash message formats (FMT records): the type characters, their
//! sizes and scale factors exactly as pymavlink's DFReader has them, and
//! the time column of each: `TimeUS` (us since boot, ArduCopter 3.4 on) or
//! `TimeMS` (ms since boot, ArduCopter 3.2 and 3.3).

/// How one format character is stored and scaled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Column {
    /// Bytes.
    pub size: usize,
    kind: Kind,
    /// Multiplier to the logged unit (0.01 for centi-, 1e-7 for degE7).
    pub scale: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F16,
    F32,
    F64,
    Text,
}

/// The column of a format character, or None for one pymavlink refuses.
pub fn column(c: u8) -> Option<Column> {
    let (size, kind, scale) = match c {
        b'a' => (64, Kind::Text, 1.0),
        b'b' | b'M' => (1, Kind::I8, 1.0),
        b'B' => (1, Kind::U8, 1.0),
        b'g' => (2, Kind::F16, 1.0),
        b'h' => (2, Kind::I16, 1.0),
        b'H' => (2, Kind::U16, 1.0),
        b'i' => (4, Kind::I32, 1.0),
        b'I' => (4, Kind::U32, 1.0),
        b'f' => (4, Kind::F32, 1.0),
        b'n' => (4, Kind::Text, 1.0),
        b'N' => (16, Kind::Text, 1.0),
        b'Z' => (64, Kind::Text, 1.0),
        b'c' => (2, Kind::I16, 0.01),
        b'C' => (2, Kind::U16, 0.01),
        b'e' => (4, Kind::I32, 0.01),
        b'E' => (4, Kind::U32, 0.01),
        b'L' => (4, Kind::I32, 1e-7),
        b'd' => (8, Kind::F64, 1.0),
        b'q' => (8, Kind::I64, 1.0),
        b'Q' => (8, Kind::U64, 1.0),
        _ => return None,
    };
    Some(Column { size, kind, scale })
}

fn f16(bits: u16) -> f64 {
    let sign = if bits & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = i32::from((bits >> 10) & 0x1f);
    let frac = f64::from(bits & 0x3ff);
    sign * match exp {
        0 => frac * 2f64.powi(-24),
        31 if frac == 0.0 => f64::INFINITY,
        31 => f64::NAN,
        e => (1.0 + frac / 1024.0) * 2f64.powi(e - 15),
    }
}

impl Column {
    /// The scaled value of `b` (at least `size` bytes); None for text.
    pub fn value(&self, b: &[u8]) -> Option<f64> {
        let b = b.get(..self.size)?;
        let raw = match self.kind {
            Kind::I8 => f64::from(b[0] as i8),
            Kind::U8 => f64::from(b[0]),
            Kind::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            Kind::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            Kind::F16 => f16(u16::from_le_bytes([b[0], b[1]])),
            Kind::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Kind::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Kind::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Kind::I64 => i64::from_le_bytes(b.try_into().ok()?) as f64,
            Kind::U64 => u64::from_le_bytes(b.try_into().ok()?) as f64,
            Kind::F64 => f64::from_le_bytes(b.try_into().ok()?),
            Kind::Text => return None,
        };
        Some(raw * self.scale)
    }

    /// The raw u64 of a `Q` or unsigned column (timestamps).
    pub fn value_u64(&self, b: &[u8]) -> Option<u64> {
        match self.kind {
            Kind::U64 | Kind::I64 => Some(u64::from_le_bytes(b.get(..8)?.try_into().ok()?)),
            _ => self.value(b).filter(|v| *v >= 0.0).map(|v| v as u64),
        }
    }
}

/// Where a format keeps its time and in what unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeColumn {
    /// Bytes from the payload's start.
    pub offset: usize,
    /// Its type.
    pub column: Column,
    /// Microseconds per logged unit: 1 for `TimeUS`, 1000 for `TimeMS`.
    pub us_per_unit: u64,
}

/// A message format from a FMT record.
#[derive(Debug, Clone, PartialEq)]
pub struct Format {
    /// Message type id.
    pub type_id: u8,
    /// Message name.
    pub name: String,
    /// Record length with the 3-byte header, as the FMT record states it.
    pub length: usize,
    /// The time column, where the first column is one: `TimeUS` or `TimeMS`.
    pub time: Option<TimeColumn>,
    /// The columns fill `length - 3` bytes exactly; records of a format
    /// that does not cannot be unpacked (pymavlink fails on each).
    pub consistent: bool,
    columns: Vec<(String, usize, Column)>,
}

/// A NUL-padded text field.
pub fn text(b: &[u8]) -> String {
    let end = b.iter().position(|c| *c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).into_owned()
}

impl Format {
    /// A format, or None when pymavlink would refuse it (an unknown type
    /// character).
    pub fn new(type_id: u8, name: &str, length: usize, chars: &str, labels: &str) -> Option<Self> {
        let mut columns = Vec::new();
        let mut offset = 0;
        let labels: Vec<&str> = if labels.is_empty() {
            Vec::new()
        } else {
            labels.split(',').collect()
        };
        for (i, c) in chars.bytes().enumerate() {
            let col = column(c)?;
            let label = labels.get(i).copied().unwrap_or("").to_string();
            columns.push((label, offset, col));
            offset += col.size;
        }
        let mut f = Self {
            type_id,
            name: name.to_string(),
            length,
            time: None,
            consistent: length >= 3 && offset == length - 3,
            columns,
        };
        // the first column only: 3.2's GPS has `TimeMS` second, and it is
        // the GPS time of week, not time since boot
        f.time = f
            .field("TimeUS")
            .filter(|(o, _)| *o == 0)
            .map(|(offset, column)| TimeColumn {
                offset,
                column,
                us_per_unit: 1,
            })
            .or_else(|| {
                f.field("TimeMS")
                    .filter(|(o, _)| *o == 0)
                    .map(|(offset, column)| TimeColumn {
                        offset,
                        column,
                        us_per_unit: 1000,
                    })
            });
        Some(f)
    }

    /// A record's time, us since boot, from its `TimeUS` or `TimeMS`
    /// column; None for a format without one (ArduCopter 3.2's EV, MODE).
    pub fn time_us(&self, payload: &[u8]) -> Option<u64> {
        let t = self.time?;
        t.column
            .value_u64(payload.get(t.offset..)?)?
            .checked_mul(t.us_per_unit)
    }

    /// A column by label: its offset in the payload and its kind.
    pub fn field(&self, label: &str) -> Option<(usize, Column)> {
        self.columns
            .iter()
            .find(|(l, _, _)| l == label)
            .map(|(_, o, c)| (*o, *c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_scales_follow_pymavlink() {
        let f = Format::new(
            1,
            "ATT",
            3 + 8 + 8,
            "Qcccc",
            "TimeUS,DesRoll,Roll,DesPitch,Pitch",
        )
        .unwrap();
        let (o, c) = f.field("DesPitch").unwrap();
        assert_eq!(o, 12);
        assert_eq!(c.value(&(-1234i16).to_le_bytes()), Some(-12.34));
        let lat = column(b'L')
            .unwrap()
            .value(&(-351234567i32).to_le_bytes())
            .unwrap();
        assert!((lat + 35.1234567).abs() < 1e-12);
        assert_eq!(
            column(b'g').unwrap().value(&0x3c00u16.to_le_bytes()),
            Some(1.0)
        );
        assert_eq!(
            column(b'g').unwrap().value(&0xc000u16.to_le_bytes()),
            Some(-2.0)
        );
        // wrong length, unknown character
        assert!(!Format::new(1, "X", 10, "Qf", "a,b").unwrap().consistent);
        assert!(Format::new(1, "X", 12, "Qw", "a,b").is_none());
        assert_eq!(text(b"IMU\0\0"), "IMU");
    }

    #[test]
    fn time_comes_from_time_us_or_time_ms() {
        // ArduCopter 3.2's IMU: TimeMS, a u32 of milliseconds
        let old = Format::new(
            2,
            "IMU",
            3 + 28,
            "Iffffff",
            "TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ",
        )
        .unwrap();
        let mut p = 123_456u32.to_le_bytes().to_vec();
        p.resize(28, 0);
        assert_eq!(old.time_us(&p), Some(123_456_000));
        let new = Format::new(
            2,
            "IMU",
            3 + 8 + 24,
            "Qffffff",
            "TimeUS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ",
        )
        .unwrap();
        let mut p = 123_456_789u64.to_le_bytes().to_vec();
        p.resize(32, 0);
        assert_eq!(new.time_us(&p), Some(123_456_789));
        // ArduCopter 3.2's EV has no time column at all
        let ev = Format::new(3, "EV", 4, "B", "Id").unwrap();
        assert_eq!(ev.time_us(&[10]), None);
        // 3.2's GPS: TimeMS second, the GPS time of week
        let gps = Format::new(4, "GPS", 3 + 5, "BI", "Status,TimeMS").unwrap();
        assert_eq!(gps.time_us(&[3, 1, 0, 0, 0]), None);
    }
}
