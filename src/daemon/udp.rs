//! The UDP link of the daemon, read on a timer instead of on every
//! datagram.
//!
//! An autopilot streams a few hundred small datagrams a second; waking
//! for each one cost the daemon more than everything else together
//! (docs/performance.md). So the socket is not in the runtime's reactor at
//! all: it is non-blocking, and a reader thread ([`spawn_reader`]) drains
//! it every `daemon.udp_drain_ms` (100 ms by default; after 2 ms while
//! datagrams keep coming, so that the socket buffer does not overflow at
//! replay speeds) and hands each drain to the session as one batch. That
//! adds at most the period to an alert and makes the wake-ups a fixed 10 a
//! second, whatever the stream rates. (Draining on a tokio timer instead cost three wake-ups of the
//! runtime per drain: the timer wheel's cascade and its self-wake.)
//! Frames are read with the mavlink crate's own reader, one datagram at a
//! time, so what counts as a frame is what its UDP connection accepts.
//!
//! `udpin` answers the last peer it heard from and sends nothing before it
//! heard one (as the crate's server mode); `udpout` sends to its address.

use super::received::Received;
use crate::mavlink::dialect::MavMessage;
use ::mavlink::error::MessageReadError;
use ::mavlink::{MAVLinkMessageRaw, MAVLinkV2MessageRaw, MavHeader, MavlinkReader};
use std::io;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::sync::Mutex;
use std::time::Duration;

/// The drain period while a drain finds many datagrams (a fast sender).
pub const DRAIN_BUSY: Duration = Duration::from_millis(2);
/// A drain that found more datagrams than this is busy (an autopilot's
/// 300 a second give 30 a drain at 100 ms).
const BUSY_DATAGRAMS: usize = 64;
/// The largest datagram read.
const MAX_DATAGRAM: usize = 65_536;
/// The receive buffer asked of the kernel (it may grant less).
const RECV_BUFFER: usize = 4 << 20;

/// A UDP link in `udpin` or `udpout` mode.
#[derive(Debug)]
pub struct UdpLink {
    sock: UdpSocket,
    /// Where replies go: the fixed address (`udpout`) or the last peer heard (`udpin`).
    peer: Mutex<Option<SocketAddr>>,
    fixed_peer: bool,
}

impl UdpLink {
    /// `udpin` on an already bound socket.
    pub fn udpin(sock: UdpSocket) -> io::Result<Self> {
        Self::new(sock, None)
    }

    /// `udpin:HOST:PORT` (bind) or `udpout:HOST:PORT` (send to).
    pub fn open(address: &str) -> io::Result<Self> {
        let bad = || {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("{address}: not a UDP link"),
            )
        };
        let (mode, rest) = address.split_once(':').ok_or_else(bad)?;
        match mode {
            "udpin" => Self::new(UdpSocket::bind(rest)?, None),
            "udpout" => {
                let to = rest.to_socket_addrs()?.next().ok_or_else(bad)?;
                let local = if to.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" };
                Self::new(UdpSocket::bind(local)?, Some(to))
            }
            _ => Err(bad()),
        }
    }

    fn new(sock: UdpSocket, to: Option<SocketAddr>) -> io::Result<Self> {
        sock.set_nonblocking(true)?;
        let _ = socket2::SockRef::from(&sock).set_recv_buffer_size(RECV_BUFFER);
        Ok(Self {
            sock,
            fixed_peer: to.is_some(),
            peer: Mutex::new(to),
        })
    }

    fn peer(&self) -> Option<SocketAddr> {
        *self.peer.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Reads every datagram waiting, without blocking, into `out` (frames
    /// and unparsable stretches); returns how many datagrams it read.
    pub fn drain(&self, buf: &mut Vec<u8>, out: &mut Vec<Received>) -> usize {
        buf.resize(MAX_DATAGRAM, 0);
        let mut n = 0;
        loop {
            match self.sock.recv_from(buf) {
                Ok((len, from)) => {
                    n += 1;
                    if !self.fixed_peer {
                        *self.peer.lock().unwrap_or_else(|p| p.into_inner()) = Some(from);
                    }
                    frames(&buf[..len], out);
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                // ICMP port unreachable from an earlier send and the like:
                // the link goes on
                Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => continue,
                Err(e) => {
                    out.push(Received::Closed(e));
                    return n;
                }
            }
        }
    }

    /// The period until the next drain after one that read `datagrams`.
    pub fn next_drain(period: Duration, datagrams: usize) -> Duration {
        if datagrams > BUSY_DATAGRAMS {
            period.min(DRAIN_BUSY)
        } else {
            period
        }
    }

    /// Sends a message as MAVLink 2 (nothing before a `udpin` peer is known).
    pub fn send(&self, header: MavHeader, msg: &MavMessage) -> io::Result<()> {
        let mut raw = MAVLinkV2MessageRaw::new();
        raw.serialize_message(header, msg);
        self.send_bytes(raw.raw_bytes())
    }

    /// Sends a frame already built (signed).
    pub fn send_raw(&self, raw: &MAVLinkMessageRaw) -> io::Result<()> {
        match raw {
            MAVLinkMessageRaw::V1(r) => self.send_bytes(r.raw_bytes()),
            MAVLinkMessageRaw::V2(r) => self.send_bytes(r.raw_bytes()),
        }
    }

    fn send_bytes(&self, bytes: &[u8]) -> io::Result<()> {
        match self.peer() {
            Some(to) => self.sock.send_to(bytes, to).map(|_| ()),
            None => Ok(()),
        }
    }
}

/// Starts the reader thread: it drains `link` on its period and sends each
/// non-empty drain as one batch; it ends when the receiver is dropped or
/// the socket fails (the failure is the batch's last item).
pub fn spawn_reader(
    link: std::sync::Arc<UdpLink>,
    period: Duration,
    tx: tokio::sync::mpsc::Sender<Vec<Received>>,
) -> io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new()
        .name("massest-udp".into())
        .spawn(move || {
            let mut buf = Vec::new();
            loop {
                let mut batch = Vec::new();
                let n = link.drain(&mut buf, &mut batch);
                let failed = matches!(batch.last(), Some(Received::Closed(_)));
                if (!batch.is_empty() && tx.blocking_send(batch).is_err())
                    || failed
                    || tx.is_closed()
                {
                    return;
                }
                std::thread::sleep(UdpLink::next_drain(period, n));
            }
        })
}

/// The frames of one datagram, each as the crate's reader accepts it.
fn frames(datagram: &[u8], out: &mut Vec<Received>) {
    let mut reader = MavlinkReader::new(datagram);
    // every frame consumes at least one byte: this bounds the loop
    for _ in 0..=datagram.len() {
        match reader.read_any_raw_message::<MavMessage>() {
            Ok(raw) => out.push(Received::Frame(Box::new(raw))),
            Err(MessageReadError::Io(_)) => return,
            Err(_) => out.push(Received::Bad),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::encode;

    /// GIVEN a udpout sender and a udpin link WHEN several datagrams wait
    /// THEN one drain reads them all, frames in order (a garbage datagram
    /// read and passed over), and the reply goes to the peer heard.
    #[test]
    fn drain_reads_everything_waiting_and_answers_the_peer() {
        let inbound = UdpLink::udpin(UdpSocket::bind("127.0.0.1:0").unwrap()).unwrap();
        let addr = inbound.sock.local_addr().unwrap();
        let out = UdpLink::open(&format!("udpout:{addr}")).unwrap();
        let h = |seq| MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: seq,
        };
        for seq in 0..5 {
            out.send(h(seq), &encode::heartbeat()).unwrap();
        }
        out.send_bytes(b"not mavlink at all").unwrap();
        std::thread::sleep(Duration::from_millis(50));
        let (mut buf, mut got) = (Vec::new(), Vec::new());
        assert_eq!(inbound.drain(&mut buf, &mut got), 6);
        let seqs: Vec<u8> = got
            .iter()
            .filter_map(|r| match r {
                Received::Frame(f) => Some(f.sequence()),
                _ => None,
            })
            .collect();
        assert_eq!(seqs, vec![0, 1, 2, 3, 4]);
        assert_eq!(inbound.drain(&mut buf, &mut got), 0, "nothing left");
        inbound.send(h(9), &encode::heartbeat()).unwrap();
        std::thread::sleep(Duration::from_millis(50));
        let mut back = Vec::new();
        assert_eq!(out.drain(&mut buf, &mut back), 1);
    }
}
