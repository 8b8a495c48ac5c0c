//! Links to the vehicle: `udpin:`, `udpout:`, `tcpin:`, `tcpout:` and
//! `serial:PORT:BAUD`; TCP and serial through the mavlink crate's async
//! connections, UDP through [`UdpLink`] (read on a timer).
//!
//! UDP keeps the crate's server-mode semantics: `udpin` answers the last
//! peer it heard from, and a send before the first datagram goes nowhere.
//! So nothing is sent before the vehicle has been heard, and a ground
//! station should not share massest's input port (give it an output link,
//! or let the router forward). `tcpin` accepts one
//! client at a time and listens again when it leaves; `tcpout` and `serial`
//! reconnect with a back-off.

use super::received::Received;
use super::udp::UdpLink;
use crate::mavlink::dialect::MavMessage;
use ::mavlink::error::MessageReadError;
use ::mavlink::{AsyncConnectable, AsyncConnection, AsyncMavConnection, MavlinkVersion, TcpConfig};
use std::io;
use std::sync::Arc;

/// A connection to share between the receive task and the senders.
pub type Conn = Arc<AsyncConnection<MavMessage>>;

/// An open link: a stream (TCP, serial) through the mavlink crate's async
/// connection, or UDP read on a timer ([`UdpLink`]).
#[derive(Clone)]
pub enum VehicleLink {
    /// TCP or serial.
    Stream(Conn),
    /// `udpin` or `udpout`.
    Udp(Arc<UdpLink>),
}

impl VehicleLink {
    /// Sends one message (or the signed frame of it).
    pub async fn send(
        &self,
        header: &::mavlink::MavHeader,
        msg: &MavMessage,
        signed: Option<&::mavlink::MAVLinkMessageRaw>,
    ) -> io::Result<()> {
        match (self, signed) {
            (Self::Udp(u), Some(raw)) => u.send_raw(raw),
            (Self::Udp(u), None) => u.send(*header, msg),
            (Self::Stream(c), Some(raw)) => c
                .send_raw(raw)
                .await
                .map(|_| ())
                .map_err(|e| io::Error::other(e.to_string())),
            (Self::Stream(c), None) => c
                .send(header, msg)
                .await
                .map(|_| ())
                .map_err(|e| io::Error::other(e.to_string())),
        }
    }
}

/// Where a link goes.
#[derive(Debug)]
pub enum LinkSpec {
    /// An address string (`udpin:127.0.0.1:14550`, ...).
    Address(String),
    /// A bound UDP socket in `udpin` mode (tests bind port 0).
    UdpIn(std::net::UdpSocket),
    /// A TCP listener in `tcpin` mode.
    TcpIn(std::net::TcpListener),
}

/// A link being opened (and reopened).
pub struct Link {
    spec: LinkSpec,
    listener: Option<tokio::net::TcpListener>,
    udp_used: bool,
}

impl Link {
    /// A link; nothing is opened yet.
    pub fn new(spec: LinkSpec) -> Self {
        Self {
            spec,
            listener: None,
            udp_used: false,
        }
    }

    /// True when the link is a stream that can end and be reopened.
    pub fn reconnects(&self) -> bool {
        match &self.spec {
            LinkSpec::Address(a) => !a.starts_with("udp"),
            LinkSpec::UdpIn(_) => false,
            LinkSpec::TcpIn(_) => true,
        }
    }

    /// Opens (or, for `tcpin`, waits for the next client of) the link.
    pub async fn open(&mut self) -> io::Result<VehicleLink> {
        let mut conn: AsyncConnection<MavMessage> = match &self.spec {
            LinkSpec::UdpIn(sock) => {
                let sock = sock.try_clone()?;
                return self.udp(|| UdpLink::udpin(sock));
            }
            LinkSpec::Address(a) if a.starts_with("udp") => {
                let a = a.clone();
                return self.udp(|| UdpLink::open(&a));
            }
            LinkSpec::TcpIn(l) => {
                if self.listener.is_none() {
                    let std = l.try_clone()?;
                    std.set_nonblocking(true)?;
                    self.listener = Some(tokio::net::TcpListener::from_std(std)?);
                }
                self.accept().await?
            }
            LinkSpec::Address(a) if a.starts_with("tcpin:") => {
                if self.listener.is_none() {
                    let addr = &a["tcpin:".len()..];
                    self.listener = Some(tokio::net::TcpListener::bind(addr).await?);
                }
                self.accept().await?
            }
            LinkSpec::Address(a) => ::mavlink::connect_async::<MavMessage>(a).await?,
        };
        conn.set_protocol_version(MavlinkVersion::V2);
        conn.set_allow_recv_any_version(true);
        Ok(VehicleLink::Stream(Arc::new(conn)))
    }

    /// A UDP link opens once (a datagram socket does not end and reopen).
    fn udp(&mut self, open: impl FnOnce() -> io::Result<UdpLink>) -> io::Result<VehicleLink> {
        if std::mem::replace(&mut self.udp_used, true) {
            return Err(io::Error::other("UDP link already open"));
        }
        Ok(VehicleLink::Udp(Arc::new(open()?)))
    }

    async fn accept(&mut self) -> io::Result<AsyncConnection<MavMessage>> {
        let listener = self
            .listener
            .as_ref()
            .ok_or_else(|| io::Error::other("no listener"))?;
        let (stream, peer) = listener.accept().await?;
        tracing::info!(%peer, "TCP client connected");
        let std = stream.into_std()?;
        TcpConfig::from_stream(std)?
            .connect_async::<MavMessage>()
            .await
    }
}

/// One receive, classified.
pub async fn receive(conn: &Conn) -> Received {
    match conn.recv_raw().await {
        Ok(raw) => Received::Frame(Box::new(raw)),
        Err(MessageReadError::Io(e)) => Received::Closed(e),
        Err(_) => Received::Bad,
    }
}

/// The header and typed message of a raw frame (None: the payload does not decode).
pub fn decode(raw: &::mavlink::MAVLinkMessageRaw) -> Option<(::mavlink::MavHeader, MavMessage)> {
    use ::mavlink::Message;
    let header = ::mavlink::MavHeader {
        system_id: raw.system_id(),
        component_id: raw.component_id(),
        sequence: raw.sequence(),
    };
    MavMessage::parse(raw.version(), raw.message_id(), raw.payload())
        .ok()
        .map(|m| (header, m))
}
