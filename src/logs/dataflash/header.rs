//! The bytes every DataFlash record starts with and the FMT record's
//! shape, shared by the reader and the writer. Its own file, so that the
//! reader does not import the module that re-exports it.

/// First byte of every record.
pub const HEAD1: u8 = 0xA3;
/// Second byte of every record.
pub const HEAD2: u8 = 0x95;
/// The type of FMT records.
pub const FMT_TYPE: u8 = 0x80;
/// A FMT record's length.
pub const FMT_LEN: usize = 89;
