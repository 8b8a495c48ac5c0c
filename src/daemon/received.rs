//! What a link's receive gave, shared by the stream links
//! ([`crate::daemon::link`]) and UDP ([`crate::daemon::udp`]): a leaf, so
//! that neither imports the other for it.

use std::io;

/// What one receive call gave.
pub enum Received {
    /// A frame whose CRC checked (its signature is not checked yet).
    Frame(Box<::mavlink::MAVLinkMessageRaw>),
    /// A frame that did not parse (counted, the link goes on).
    Bad,
    /// The link ended.
    Closed(io::Error),
}
