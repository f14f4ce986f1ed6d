//! The Foxglove WebSocket protocol (`foxglove.websocket.v1`), the part a live view needs:
//! the server's `serverInfo`, `advertise` and `status` messages (JSON text frames), the
//! client's `subscribe` and `unsubscribe` (JSON text frames) and the binary message-data
//! frame (opcode `0x01`, little-endian subscription id `u32`, timestamp `u64` in ns, then
//! the message, here its CDR bytes).

use serde_json::{Value, json};

/// The WebSocket subprotocol a client must offer (`Sec-WebSocket-Protocol`).
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// Opcode of a binary message-data frame (server to client).
pub const OP_MESSAGE_DATA: u8 = 0x01;

/// Bytes before the message in a message-data frame (opcode, subscription id, timestamp).
pub const MESSAGE_DATA_HEADER: usize = 1 + 4 + 8;

/// Level of a `status` message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StatusLevel {
    /// Information.
    Info = 0,
    /// A request was refused or ignored.
    Warning = 1,
    /// An error.
    Error = 2,
}

/// One advertised channel: a session service with its MCAP schema.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// Channel id (unique per server, from 1).
    pub id: u32,
    /// Topic: the service name, as the MCAP log names it (`telerehab/<session>/...`).
    pub topic: String,
    /// Schema name (`telerehab_msgs/msg/ControllerTelemetry`).
    pub schema_name: String,
    /// The `ros2msg` schema text, the same as the MCAP log's.
    pub schema: String,
}

/// The `serverInfo` message sent right after the handshake.
pub fn server_info(name: &str, session: &str, session_id: u64, protocol_version: u32) -> String {
    json!({
        "op": "serverInfo",
        "name": name,
        "capabilities": [],
        "supportedEncodings": [],
        "metadata": {
            "session": session,
            "session_id": session_id.to_string(),
            "protocol_version": protocol_version.to_string(),
        },
        "sessionId": format!("{session}-{session_id:016x}"),
    })
    .to_string()
}

/// The `advertise` message of `channels`: `cdr` messages with `ros2msg` schemas, as in
/// the MCAP log.
pub fn advertise(channels: &[ChannelInfo]) -> String {
    let list: Vec<Value> = channels
        .iter()
        .map(|c| {
            json!({
                "id": c.id,
                "topic": c.topic,
                "encoding": "cdr",
                "schemaName": c.schema_name,
                "schema": c.schema,
                "schemaEncoding": "ros2msg",
            })
        })
        .collect();
    json!({"op": "advertise", "channels": list}).to_string()
}

/// A `status` message.
pub fn status(level: StatusLevel, message: &str) -> String {
    json!({"op": "status", "level": level as u8, "message": message}).to_string()
}

/// A binary message-data frame: subscription `subscription`, timestamp `stamp_ns` (ns
/// since the Unix epoch), `payload`.
pub fn message_data(subscription: u32, stamp_ns: u64, payload: &[u8]) -> Vec<u8> {
    let mut f = Vec::with_capacity(MESSAGE_DATA_HEADER + payload.len());
    f.push(OP_MESSAGE_DATA);
    f.extend_from_slice(&subscription.to_le_bytes());
    f.extend_from_slice(&stamp_ns.to_le_bytes());
    f.extend_from_slice(payload);
    f
}

/// A message-data frame split into `(subscription, stamp_ns, payload)`; `None` when it is
/// not one (the inverse of [`message_data`], for clients and tests).
pub fn parse_message_data(frame: &[u8]) -> Option<(u32, u64, &[u8])> {
    if frame.len() < MESSAGE_DATA_HEADER || frame[0] != OP_MESSAGE_DATA {
        return None;
    }
    let sub = u32::from_le_bytes(frame[1..5].try_into().ok()?);
    let stamp = u64::from_le_bytes(frame[5..13].try_into().ok()?);
    Some((sub, stamp, &frame[MESSAGE_DATA_HEADER..]))
}

/// A client request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ClientOp {
    /// `subscribe`: `(subscription id, channel id)` pairs.
    Subscribe(Vec<(u32, u32)>),
    /// `unsubscribe`: subscription ids.
    Unsubscribe(Vec<u32>),
    /// Any other operation (named), which this server does not offer.
    Unsupported(String),
}

/// Parses a client's text frame; the error says what is wrong with it.
pub fn parse_client_op(text: &str) -> Result<ClientOp, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    let op = v.get("op").and_then(Value::as_str).ok_or("no `op` field")?;
    let id = |x: &Value, key: &str| -> Result<u32, String> {
        x.get(key)
            .and_then(Value::as_u64)
            .and_then(|n| u32::try_from(n).ok())
            .ok_or_else(|| format!("{op}: `{key}` is not a u32"))
    };
    match op {
        "subscribe" => {
            let subs = v
                .get("subscriptions")
                .and_then(Value::as_array)
                .ok_or("subscribe: no `subscriptions` array")?;
            let pairs = subs
                .iter()
                .map(|s| Ok((id(s, "id")?, id(s, "channelId")?)))
                .collect::<Result<Vec<_>, String>>()?;
            Ok(ClientOp::Subscribe(pairs))
        }
        "unsubscribe" => {
            let ids = v
                .get("subscriptionIds")
                .and_then(Value::as_array)
                .ok_or("unsubscribe: no `subscriptionIds` array")?;
            let ids = ids
                .iter()
                .map(|x| {
                    x.as_u64()
                        .and_then(|n| u32::try_from(n).ok())
                        .ok_or_else(|| "unsubscribe: an id is not a u32".to_string())
                })
                .collect::<Result<Vec<_>, String>>()?;
            Ok(ClientOp::Unsubscribe(ids))
        }
        other => Ok(ClientOp::Unsupported(other.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_data_round_trips_little_endian() {
        let f = message_data(0x0102_0304, 0x1122_3344_5566_7788, b"abc");
        assert_eq!(f[0], 0x01);
        assert_eq!(&f[1..5], &[4, 3, 2, 1]);
        assert_eq!(f[5], 0x88);
        assert_eq!(
            parse_message_data(&f),
            Some((0x0102_0304, 0x1122_3344_5566_7788, &b"abc"[..]))
        );
        assert_eq!(parse_message_data(&f[..12]), None);
        let mut g = f.clone();
        g[0] = 2;
        assert_eq!(parse_message_data(&g), None);
    }

    #[test]
    fn client_ops_parse_and_bad_ones_are_named() {
        assert_eq!(
            parse_client_op(
                r#"{"op":"subscribe","subscriptions":[{"id":7,"channelId":2},{"id":8,"channelId":3}]}"#
            ),
            Ok(ClientOp::Subscribe(vec![(7, 2), (8, 3)]))
        );
        assert_eq!(
            parse_client_op(r#"{"op":"unsubscribe","subscriptionIds":[7]}"#),
            Ok(ClientOp::Unsubscribe(vec![7]))
        );
        assert_eq!(
            parse_client_op(r#"{"op":"getParameters","parameterNames":[]}"#),
            Ok(ClientOp::Unsupported("getParameters".into()))
        );
        let e = parse_client_op(r#"{"op":"subscribe","subscriptions":[{"id":-1,"channelId":2}]}"#)
            .unwrap_err();
        assert!(e.contains("`id`"), "{e}");
        assert!(parse_client_op("{").unwrap_err().starts_with("not JSON"));
        assert_eq!(parse_client_op("{}").unwrap_err(), "no `op` field");
    }

    #[test]
    fn advertise_names_cdr_and_ros2msg() {
        let a: Value = serde_json::from_str(&advertise(&[ChannelInfo {
            id: 1,
            topic: "telerehab/s/patient/telemetry".into(),
            schema_name: "telerehab_msgs/msg/ControllerTelemetry".into(),
            schema: "uint32 role\n".into(),
        }]))
        .unwrap();
        assert_eq!(a["op"], "advertise");
        let c = &a["channels"][0];
        assert_eq!(c["encoding"], "cdr");
        assert_eq!(c["schemaEncoding"], "ros2msg");
        assert_eq!(c["schema"], "uint32 role\n");
        let s: Value = serde_json::from_str(&server_info("n", "s", 5, 3)).unwrap();
        assert_eq!(s["op"], "serverInfo");
        assert!(s["capabilities"].as_array().unwrap().is_empty());
    }
}
