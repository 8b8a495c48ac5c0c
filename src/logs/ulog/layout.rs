//! ULog message formats (`F` records: `name:type field;type[n] field;...`)
//! flattened into field offsets, named as pyulog names them: `gyro_rad[0]`,
//! `nested.field`, `nested[1].field`. The size a data record must have is
//! pyulog's too: every field but the trailing `_padding` ones, which the
//! PX4 logger does not write.

use std::collections::HashMap;
use thiserror::Error;

/// Why a format could not be used.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum LayoutError {
    /// The definition is not `name:fields`.
    #[error("malformed format definition")]
    Malformed,
    /// A field type that is neither a ULog scalar nor a defined format.
    #[error("unknown type {0}")]
    UnknownType(String),
    /// Nested types deeper than [`MAX_DEPTH`] (or a cycle).
    #[error("nested types too deep")]
    TooDeep,
    /// Larger than a ULog record can be.
    #[error("format larger than a record")]
    TooLarge,
}

/// Deepest nesting accepted (PX4's deepest is 2).
pub const MAX_DEPTH: usize = 8;
/// Largest flattened size, bytes (a record's size is a u16).
const MAX_SIZE: usize = u16::MAX as usize;

/// A ULog scalar type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    /// int8_t
    I8,
    /// uint8_t
    U8,
    /// int16_t
    I16,
    /// uint16_t
    U16,
    /// int32_t
    I32,
    /// uint32_t
    U32,
    /// int64_t
    I64,
    /// uint64_t
    U64,
    /// float
    F32,
    /// double
    F64,
    /// bool
    Bool,
    /// char
    Char,
}

impl Scalar {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "int8_t" => Self::I8,
            "uint8_t" => Self::U8,
            "int16_t" => Self::I16,
            "uint16_t" => Self::U16,
            "int32_t" => Self::I32,
            "uint32_t" => Self::U32,
            "int64_t" => Self::I64,
            "uint64_t" => Self::U64,
            "float" => Self::F32,
            "double" => Self::F64,
            "bool" => Self::Bool,
            "char" => Self::Char,
            _ => return None,
        })
    }

    /// Bytes.
    pub fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 | Self::Bool | Self::Char => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::I64 | Self::U64 | Self::F64 => 8,
        }
    }
}

/// One field of a definition, before flattening.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldDef {
    /// Scalar or nested type name.
    pub ty: String,
    /// Array length; 0 for a single value.
    pub array: usize,
    /// Field name.
    pub name: String,
}

/// Parses an `F` record's text into its name and fields.
pub fn parse_format(text: &str) -> Result<(String, Vec<FieldDef>), LayoutError> {
    let (name, fields) = text.split_once(':').ok_or(LayoutError::Malformed)?;
    if name.is_empty() {
        return Err(LayoutError::Malformed);
    }
    let mut out = Vec::new();
    for f in fields.split(';').filter(|f| !f.is_empty()) {
        let (ty, fname) = f.split_once(' ').ok_or(LayoutError::Malformed)?;
        let (ty, array) = match ty.split_once('[') {
            None => (ty, 0),
            Some((t, rest)) => {
                let n: usize = rest
                    .strip_suffix(']')
                    .and_then(|n| n.parse().ok())
                    .ok_or(LayoutError::Malformed)?;
                if n > MAX_SIZE {
                    return Err(LayoutError::TooLarge);
                }
                (t, n)
            }
        };
        out.push(FieldDef {
            ty: ty.to_string(),
            array,
            name: fname.trim_end_matches('\0').to_string(),
        });
    }
    Ok((name.to_string(), out))
}

/// Where a scalar sits in a data record's payload (after its msg_id).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldRef {
    /// Its type.
    pub ty: Scalar,
    /// Bytes from the payload's start.
    pub offset: usize,
}

impl FieldRef {
    /// The value as f64, or None when the payload is too short.
    pub fn get(&self, payload: &[u8]) -> Option<f64> {
        let b = payload.get(self.offset..self.offset + self.ty.size())?;
        let arr = |n: usize| -> [u8; 8] {
            let mut a = [0u8; 8];
            a[..n].copy_from_slice(&b[..n]);
            a
        };
        Some(match self.ty {
            Scalar::I8 => f64::from(b[0] as i8),
            Scalar::U8 | Scalar::Bool | Scalar::Char => f64::from(b[0]),
            Scalar::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            Scalar::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            Scalar::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Scalar::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Scalar::I64 => i64::from_le_bytes(arr(8)) as f64,
            Scalar::U64 => u64::from_le_bytes(arr(8)) as f64,
            Scalar::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Scalar::F64 => f64::from_le_bytes(arr(8)),
        })
    }

    /// The value as u64 (timestamps), or None when short or not an integer.
    pub fn get_u64(&self, payload: &[u8]) -> Option<u64> {
        match self.ty {
            Scalar::U64 | Scalar::I64 => {
                let b = payload.get(self.offset..self.offset + 8)?;
                Some(u64::from_le_bytes(b.try_into().ok()?))
            }
            _ => self.get(payload).filter(|v| *v >= 0.0).map(|v| v as u64),
        }
    }
}

/// A format flattened: every scalar's place, and the record size.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Layout {
    /// The payload size a data record has (without msg_id, without
    /// trailing padding).
    pub size: usize,
    fields: HashMap<String, FieldRef>,
    /// The `timestamp` field, where there is one.
    pub timestamp: Option<FieldRef>,
}

impl Layout {
    /// Flattens `name` using the definitions in `formats`.
    pub fn flatten(
        name: &str,
        formats: &HashMap<String, Vec<FieldDef>>,
    ) -> Result<Self, LayoutError> {
        // count first, so that a format of huge nested arrays is refused
        // before a name is made for each of its elements
        if count(name, formats, 0)? > MAX_SIZE {
            return Err(LayoutError::TooLarge);
        }
        let mut flat: Vec<(String, Scalar)> = Vec::new();
        walk(name, "", formats, 0, &mut flat)?;
        while flat.last().is_some_and(|(n, _)| n.starts_with("_padding")) {
            flat.pop();
        }
        let mut layout = Layout::default();
        let mut offset = 0;
        for (fname, ty) in flat {
            let f = FieldRef { ty, offset };
            if fname == "timestamp" && layout.timestamp.is_none() {
                layout.timestamp = Some(f);
            }
            layout.fields.entry(fname).or_insert(f);
            offset += ty.size();
        }
        layout.size = offset;
        Ok(layout)
    }

    /// A field by its flattened name (`x`, `values[3]`, `q_d[0]`).
    pub fn field(&self, name: &str) -> Option<FieldRef> {
        self.fields.get(name).copied()
    }

    /// Every field by its flattened name, in no particular order.
    pub fn fields(&self) -> impl Iterator<Item = (&str, FieldRef)> {
        self.fields.iter().map(|(n, f)| (n.as_str(), *f))
    }
}

/// Scalars in `ty` flattened, stopping as soon as they exceed [`MAX_SIZE`].
fn count(
    ty: &str,
    formats: &HashMap<String, Vec<FieldDef>>,
    depth: usize,
) -> Result<usize, LayoutError> {
    if depth > MAX_DEPTH {
        return Err(LayoutError::TooDeep);
    }
    let fields = formats
        .get(ty)
        .ok_or_else(|| LayoutError::UnknownType(ty.to_string()))?;
    let mut n = 0usize;
    for f in fields {
        let one = match Scalar::parse(&f.ty) {
            Some(_) => 1,
            None => count(&f.ty, formats, depth + 1)?,
        };
        n = n.saturating_add(one.saturating_mul(f.array.max(1)));
        if n > MAX_SIZE {
            return Err(LayoutError::TooLarge);
        }
    }
    Ok(n)
}

fn walk(
    ty: &str,
    prefix: &str,
    formats: &HashMap<String, Vec<FieldDef>>,
    depth: usize,
    out: &mut Vec<(String, Scalar)>,
) -> Result<(), LayoutError> {
    if depth > MAX_DEPTH {
        return Err(LayoutError::TooDeep);
    }
    let fields = formats
        .get(ty)
        .ok_or_else(|| LayoutError::UnknownType(ty.to_string()))?;
    for f in fields {
        let name = format!("{prefix}{}", f.name);
        match Scalar::parse(&f.ty) {
            Some(s) => {
                if f.array == 0 {
                    out.push((name, s));
                } else {
                    for i in 0..f.array {
                        out.push((format!("{name}[{i}]"), s));
                    }
                }
            }
            None if f.array == 0 => walk(&f.ty, &format!("{name}."), formats, depth + 1, out)?,
            None => {
                for i in 0..f.array {
                    walk(&f.ty, &format!("{name}[{i}]."), formats, depth + 1, out)?;
                }
            }
        }
        if out.len() > MAX_SIZE {
            return Err(LayoutError::TooLarge);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn formats(defs: &[&str]) -> HashMap<String, Vec<FieldDef>> {
        defs.iter().map(|d| parse_format(d).unwrap()).collect()
    }

    #[test]
    fn fields_flatten_with_pyulog_names_and_offsets() {
        let f = formats(&[
            "sensor_combined:uint64_t timestamp;float[3] gyro_rad;uint32_t gyro_integral_dt;int32_t accelerometer_timestamp_relative;float[3] accelerometer_m_s2;uint8_t[4] _padding0;",
        ]);
        let l = Layout::flatten("sensor_combined", &f).unwrap();
        assert_eq!(l.size, 8 + 12 + 4 + 4 + 12); // trailing padding not logged
        assert_eq!(l.timestamp.unwrap().offset, 0);
        assert_eq!(l.field("gyro_rad[2]").unwrap().offset, 16);
        assert_eq!(l.field("accelerometer_m_s2[0]").unwrap().offset, 28);
        assert_eq!(l.field("_padding0[0]"), None);
    }

    #[test]
    fn nested_types_and_inner_padding_count() {
        let f = formats(&[
            "inner:uint8_t a;uint8_t[3] _padding0;float b;",
            "outer:uint64_t timestamp;inner one;inner[2] two;uint16_t last;",
        ]);
        let l = Layout::flatten("outer", &f).unwrap();
        assert_eq!(l.size, 8 + 8 + 16 + 2);
        assert_eq!(l.field("one.b").unwrap().offset, 12);
        assert_eq!(l.field("two[1].a").unwrap().offset, 24);
        assert_eq!(l.field("last").unwrap().offset, 32);
    }

    #[test]
    fn values_decode_little_endian() {
        let mut p = vec![0u8; 16];
        p[0..8].copy_from_slice(&123_456_789u64.to_le_bytes());
        p[8..12].copy_from_slice(&(-1.5f32).to_le_bytes());
        p[12..14].copy_from_slice(&1900u16.to_le_bytes());
        let t = FieldRef {
            ty: Scalar::U64,
            offset: 0,
        };
        assert_eq!(t.get_u64(&p), Some(123_456_789));
        assert_eq!(
            FieldRef {
                ty: Scalar::F32,
                offset: 8
            }
            .get(&p),
            Some(-1.5)
        );
        assert_eq!(
            FieldRef {
                ty: Scalar::U16,
                offset: 12
            }
            .get(&p),
            Some(1900.0)
        );
        assert_eq!(
            FieldRef {
                ty: Scalar::F64,
                offset: 12
            }
            .get(&p),
            None
        );
    }

    #[test]
    fn bad_definitions_are_errors_not_panics() {
        assert_eq!(parse_format("nocolon"), Err(LayoutError::Malformed));
        assert_eq!(parse_format("t:float[x] a;"), Err(LayoutError::Malformed));
        assert_eq!(
            parse_format("t:float[99999999] a;"),
            Err(LayoutError::TooLarge)
        );
        let f = formats(&["a:b x;", "b:a y;", "c:nosuch z;"]);
        assert_eq!(Layout::flatten("a", &f), Err(LayoutError::TooDeep));
        // 65535^3 elements: refused by the count, at once
        let big = formats(&["a:b[65535] x;", "b:c[65535] y;", "c:uint8_t[65535] z;"]);
        assert_eq!(Layout::flatten("a", &big), Err(LayoutError::TooLarge));
        assert!(matches!(
            Layout::flatten("c", &f),
            Err(LayoutError::UnknownType(_))
        ));
        assert!(matches!(
            Layout::flatten("zzz", &f),
            Err(LayoutError::UnknownType(_))
        ));
    }
}
