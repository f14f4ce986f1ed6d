//! Wire protocol: `#[repr(C)]`, fixed-size, versioned payloads exchanged over iceoryx2.
//!
//! Every payload starts with a [`Header`] (protocol version, message kind, session id,
//! publisher epoch, sequence number, send timestamp). All fields are little-endian plain
//! numbers (`u32`, `u64`, `i64`, `f64` and fixed `f64` arrays), laid out without padding, so
//! that the bytes of a payload are also its ROS 2 CDR encoding after the 4-byte
//! encapsulation header: the MCAP logger stores them as `ros2msg`/`cdr` and standard readers
//! (the official mcap libraries, Foxglove) decode them to named fields. Any bit pattern is a
//! valid value of every payload type, which is what lets [`Wire::from_bytes`] be safe.
//!
//! Units: SI (m, m/s, N, N*s/m, J); timestamps are `CLOCK_MONOTONIC` nanoseconds, shared
//! by every process of one machine. Vectors carry [`MAX_DOF`] slots; `dof` says how many are
//! used, the rest are zero.

use iceoryx2::prelude::ZeroCopySend;

mod messages;
mod validate;

pub use messages::{
    ControllerTelemetry, DeviceCommand, DeviceState, SitePacket, WatchdogEvent, command_mode,
    controller_state, device_status, event_kind, packet_channel, role, watchdog_flags,
};
pub use validate::{MAX_SOURCE_RATE_HZ, Reject, RejectCounters, SEQUENCE_SLACK, Validator};

/// Protocol version carried by every header; a receiver rejects any other.
pub const PROTOCOL_VERSION: u32 = 2;

/// Number of vector slots in every payload (degrees of freedom or Cartesian axes).
pub const MAX_DOF: usize = 6;

/// Message kinds, carried in the header so a payload cannot be mistaken for another.
pub mod kind {
    /// [`super::DeviceState`].
    pub const DEVICE_STATE: u32 = 1;
    /// [`super::DeviceCommand`].
    pub const DEVICE_COMMAND: u32 = 2;
    /// [`super::SitePacket`].
    pub const SITE_PACKET: u32 = 3;
    /// [`super::ControllerTelemetry`].
    pub const CONTROLLER_TELEMETRY: u32 = 4;
    /// [`super::WatchdogEvent`].
    pub const WATCHDOG_EVENT: u32 = 5;
}

/// Header of every payload (48 bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
pub struct Header {
    /// Protocol version ([`PROTOCOL_VERSION`]).
    pub version: u32,
    /// Message kind (see [`kind`]).
    pub kind: u32,
    /// Session id: a hash of the session name ([`session_id`]).
    pub session_id: u64,
    /// Publisher epoch: random per publisher instance; a restarted publisher gets a new one
    /// and starts its sequence again at zero.
    pub epoch: u64,
    /// Sequence number, per publisher, starting at 0 and incremented by one per message.
    pub seq: u64,
    /// Send time (ns, `CLOCK_MONOTONIC`).
    pub stamp_ns: u64,
    /// Reserved, zero.
    pub reserved: u64,
}

/// The session id of a session name: 64-bit FNV-1a (stable across languages).
pub fn session_id(name: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.as_bytes() {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// One field of a payload, for schema generation and finiteness checks.
pub trait WireField: Copy {
    /// The ROS 2 msg type of the field (`float64[6]`, `uint64`, ...).
    const ROS_TYPE: &'static str;
    /// False when any floating-point component is NaN or infinite.
    fn is_finite_value(&self) -> bool;
}

impl WireField for u32 {
    const ROS_TYPE: &'static str = "uint32";
    fn is_finite_value(&self) -> bool {
        true
    }
}
impl WireField for u64 {
    const ROS_TYPE: &'static str = "uint64";
    fn is_finite_value(&self) -> bool {
        true
    }
}
impl WireField for i64 {
    const ROS_TYPE: &'static str = "int64";
    fn is_finite_value(&self) -> bool {
        true
    }
}
impl WireField for f64 {
    const ROS_TYPE: &'static str = "float64";
    fn is_finite_value(&self) -> bool {
        self.is_finite()
    }
}
impl WireField for [f64; MAX_DOF] {
    const ROS_TYPE: &'static str = "float64[6]";
    fn is_finite_value(&self) -> bool {
        self.iter().all(|x| x.is_finite())
    }
}

/// ROS 2 msg definition of [`Header`], as a dependent type of every schema; each field's
/// meaning and unit as a `#` comment.
pub const HEADER_MSG: &str = "\
uint32 version  # Protocol version (PROTOCOL_VERSION).
uint32 kind  # Message kind.
uint64 session_id  # Session id: 64-bit FNV-1a of the session name.
uint64 epoch  # Publisher epoch: random per publisher instance.
uint64 seq  # Sequence number per publisher, from 0, +1 per message.
uint64 stamp_ns  # Send time (ns, CLOCK_MONOTONIC).
uint64 reserved  # Reserved, zero.
";

/// A field's doc comment as a one-line `ros2msg` comment (`  # Handle velocity (m/s).`):
/// the lines joined, rustdoc link markup removed. Empty for an undocumented field.
pub fn schema_comment(doc: &[&str]) -> String {
    let text = doc
        .iter()
        .map(|l| l.trim())
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
        .replace("[`", "")
        .replace("`]", "")
        .replace('`', "");
    if text.is_empty() {
        String::new()
    } else {
        format!("  # {text}")
    }
}

/// The 4-byte CDR encapsulation header (little-endian plain CDR) that precedes a payload
/// stored in MCAP with `message_encoding = "cdr"`.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// A payload type of the wire protocol.
///
/// # Safety
/// Implementors are `#[repr(C)]`, have no padding and contain only plain numbers, so that
/// every byte pattern of `size_of::<Self>()` bytes is a valid value. The `wire_message!`
/// macro checks the padding at compile time.
pub unsafe trait Wire:
    'static + Copy + Default + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend
{
    /// Kind carried in the header.
    const KIND: u32;
    /// Schema name (`telerehab_msgs/msg/DeviceState`).
    const SCHEMA_NAME: &'static str;
    /// The header.
    fn header(&self) -> &Header;
    /// The header, mutable.
    fn header_mut(&mut self) -> &mut Header;
    /// False when any floating-point field is NaN or infinite.
    fn all_finite(&self) -> bool;
    /// Further structural checks (e.g. `dof <= MAX_DOF`); `None` means well-formed.
    fn malformed(&self) -> Option<&'static str>;
    /// The ROS 2 msg definition of the type (fields after the header).
    fn msg_fields() -> String;

    /// The complete `ros2msg` schema text, with the header as a dependent type.
    fn ros2msg_schema() -> String {
        format!(
            "telerehab_msgs/WireHeader header\n{}\n{}\nMSG: telerehab_msgs/WireHeader\n{}",
            Self::msg_fields(),
            "=".repeat(80),
            HEADER_MSG
        )
    }

    /// The payload's bytes (its in-memory, little-endian representation).
    fn as_bytes(&self) -> &[u8] {
        // SAFETY: `Self` has no padding (trait contract), so every byte is initialised.
        unsafe {
            core::slice::from_raw_parts(
                (self as *const Self).cast::<u8>(),
                core::mem::size_of::<Self>(),
            )
        }
    }

    /// A payload from exactly `size_of::<Self>()` bytes; `None` for any other length.
    fn from_bytes(bytes: &[u8]) -> Option<Self> {
        if bytes.len() != core::mem::size_of::<Self>() {
            return None;
        }
        // SAFETY: length checked; any bit pattern is valid (trait contract); unaligned read.
        Some(unsafe { core::ptr::read_unaligned(bytes.as_ptr().cast::<Self>()) })
    }

    /// The CDR encoding (encapsulation header + payload bytes), as logged in MCAP.
    fn to_cdr(&self, out: &mut Vec<u8>) {
        out.clear();
        out.extend_from_slice(&CDR_LE_HEADER);
        out.extend_from_slice(self.as_bytes());
    }

    /// Decodes a CDR-encoded payload as written by [`Wire::to_cdr`].
    fn from_cdr(bytes: &[u8]) -> Option<Self> {
        if bytes.len() < 4 || bytes[..4] != CDR_LE_HEADER {
            return None;
        }
        Self::from_bytes(&bytes[4..])
    }
}

/// Defines a payload struct and its [`Wire`] implementation from one field list.
macro_rules! wire_message {
    (
        $(#[$meta:meta])*
        pub struct $name:ident : kind = $kind:expr, schema = $schema:literal {
            $( $(#[doc = $doc:literal])* pub $field:ident : $ty:ty, )*
        }
        malformed($s:ident) $malformed:block
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Default, iceoryx2::prelude::ZeroCopySend)]
        #[type_name($schema)]
        #[repr(C)]
        pub struct $name {
            /// Header.
            pub header: $crate::wire::Header,
            $( $(#[doc = $doc])* pub $field: $ty, )*
        }

        // No padding: the size is the sum of the field sizes.
        const _: () = assert!(
            core::mem::size_of::<$name>()
                == core::mem::size_of::<$crate::wire::Header>() $( + core::mem::size_of::<$ty>() )*
        );

        // SAFETY: repr(C), plain numbers only, no padding (asserted above).
        unsafe impl $crate::wire::Wire for $name {
            const KIND: u32 = $kind;
            const SCHEMA_NAME: &'static str = $schema;
            fn header(&self) -> &$crate::wire::Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut $crate::wire::Header {
                &mut self.header
            }
            fn all_finite(&self) -> bool {
                true $( && $crate::wire::WireField::is_finite_value(&self.$field) )*
            }
            fn malformed(&self) -> Option<&'static str> {
                let $s = self;
                $malformed
            }
            fn msg_fields() -> String {
                let mut s = String::new();
                $(
                    s.push_str(<$ty as $crate::wire::WireField>::ROS_TYPE);
                    s.push(' ');
                    s.push_str(stringify!($field));
                    // The field's doc comment (meaning and unit) as a `#` comment.
                    s.push_str(&$crate::wire::schema_comment(&[$($doc),*]));
                    s.push('\n');
                )*
                s
            }
        }
    };
}
pub(crate) use wire_message;

/// Copies the first `n` components of a slice into a wire vector (the rest zero).
pub fn to_wire_vec(v: &[f64]) -> [f64; MAX_DOF] {
    let mut out = [0.0; MAX_DOF];
    for (o, x) in out.iter_mut().zip(v.iter()) {
        *o = *x;
    }
    out
}
