//! The live view: a real `telerehab session --sim --live ADDR` (real processes, real
//! iceoryx2 shared memory) watched by a real WebSocket client speaking the Foxglove
//! WebSocket protocol (`foxglove.websocket.v1`), as Foxglove does.

mod io_common;

use std::collections::BTreeMap;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use io_common::*;
use serde_json::Value;
use telerehab_io::live::protocol::{SUBPROTOCOL, parse_message_data};
use telerehab_io::logger::read::read_log;
use telerehab_io::transport::ServiceNames;
use telerehab_io::wire::{
    ControllerTelemetry, DeviceCommand, DeviceState, SitePacket, WatchdogEvent, Wire,
};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

/// A port nobody listens on now (the session binds it a moment later).
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// `telerehab session --sim --json --live 127.0.0.1:PORT` (the `telerehab` binary alone).
fn live_session(name: &str, out: &Path, duration: f64, port: u16) -> Guard {
    Guard::spawn(
        Command::new(telerehab())
            .args(["session", "--sim", "--json", "--name", name])
            .arg("--out")
            .arg(out)
            .args(["--duration", &duration.to_string()])
            .args(["--live", &format!("127.0.0.1:{port}")])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    )
}

/// Connects (retrying while the session starts) and does the WebSocket handshake,
/// offering `subprotocol` if given.
fn connect(
    addr: SocketAddr,
    subprotocol: Option<&str>,
) -> Result<WebSocket<TcpStream>, tungstenite::Error> {
    let until = Instant::now() + Duration::from_secs(60);
    let stream = loop {
        match TcpStream::connect(addr) {
            Ok(s) => break s,
            Err(e) if Instant::now() > until => panic!("cannot connect to {addr}: {e}"),
            Err(_) => std::thread::sleep(Duration::from_millis(50)),
        }
    };
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let mut req = format!("ws://{addr}").into_client_request().unwrap();
    if let Some(p) = subprotocol {
        req.headers_mut()
            .insert("Sec-WebSocket-Protocol", p.parse().unwrap());
    }
    match tungstenite::client(req, stream) {
        Ok((ws, resp)) => {
            if subprotocol.is_some() {
                assert_eq!(
                    resp.headers()["Sec-WebSocket-Protocol"],
                    SUBPROTOCOL,
                    "the server must choose the Foxglove subprotocol"
                );
            }
            Ok(ws)
        }
        Err(tungstenite::HandshakeError::Failure(e)) => Err(e),
        Err(tungstenite::HandshakeError::Interrupted(_)) => unreachable!("blocking stream"),
    }
}

/// The next text frame as JSON.
fn read_json(ws: &mut WebSocket<TcpStream>) -> Value {
    loop {
        match ws.read().expect("a text frame") {
            Message::Text(t) => return serde_json::from_str(t.as_str()).unwrap(),
            Message::Ping(_) | Message::Pong(_) => {}
            m => panic!("expected a text frame, got {m:?}"),
        }
    }
}

/// Reads `serverInfo` and `advertise`; returns topic -> advertised channel.
fn hello(ws: &mut WebSocket<TcpStream>, name: &str) -> BTreeMap<String, Value> {
    let info = read_json(ws);
    assert_eq!(info["op"], "serverInfo", "{info}");
    assert_eq!(info["metadata"]["session"], name);
    let adv = read_json(ws);
    assert_eq!(adv["op"], "advertise", "{adv}");
    adv["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| (c["topic"].as_str().unwrap().to_string(), c.clone()))
        .collect()
}

fn subscribe(ws: &mut WebSocket<TcpStream>, subs: &[(u32, u64)]) {
    let list: Vec<Value> = subs
        .iter()
        .map(|(id, chan)| serde_json::json!({"id": id, "channelId": chan}))
        .collect();
    let msg = serde_json::json!({"op": "subscribe", "subscriptions": list});
    ws.send(Message::text(msg.to_string())).unwrap();
}

fn expect_schema<T: Wire>(channels: &BTreeMap<String, Value>, topic: &str) {
    let c = channels
        .get(topic)
        .unwrap_or_else(|| panic!("{topic} not advertised"));
    assert_eq!(c["encoding"], "cdr");
    assert_eq!(c["schemaEncoding"], "ros2msg");
    assert_eq!(c["schemaName"], T::SCHEMA_NAME);
    assert_eq!(c["schema"].as_str().unwrap(), T::ros2msg_schema());
}

fn summary(run: Guard) -> Value {
    let o = run.wait_output(Duration::from_secs(120));
    assert!(
        o.status.success(),
        "session failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

#[test]
fn a_foxglove_client_subscribes_and_receives_the_sessions_samples_while_it_runs() {
    let name = unique("live");
    let out = out_dir(&name);
    let port = free_port();
    let run = live_session(&name, &out, 4.0, port);
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let mut ws = connect(addr, Some(SUBPROTOCOL)).expect("handshake");
    let channels = hello(&mut ws, &name);

    // The channels are the logger's: every service, the same schema texts.
    let n = ServiceNames::new(&name);
    let mut expected = vec![n.device_state("patient"), n.device_command("patient")];
    for site in ["patient", "therapist"] {
        expected.extend([n.link(site), n.telemetry(site), n.events(site)]);
    }
    expected.sort();
    assert_eq!(channels.keys().cloned().collect::<Vec<_>>(), expected);
    expect_schema::<DeviceState>(&channels, &n.device_state("patient"));
    expect_schema::<DeviceCommand>(&channels, &n.device_command("patient"));
    expect_schema::<SitePacket>(&channels, &n.link("therapist"));
    expect_schema::<ControllerTelemetry>(&channels, &n.telemetry("patient"));
    expect_schema::<WatchdogEvent>(&channels, &n.events("patient"));

    let tele_topic = n.telemetry("patient");
    let state_topic = n.device_state("patient");
    let chan = |t: &str| channels[t]["id"].as_u64().unwrap();
    subscribe(&mut ws, &[(7, chan(&tele_topic)), (9, chan(&state_topic))]);

    // Read until the session ends and closes the connection.
    let mut frames: BTreeMap<u32, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
    let mut during_run = 0usize;
    loop {
        match ws.read() {
            Ok(Message::Binary(b)) => {
                let (sub, stamp, payload) = parse_message_data(&b).expect("a message-data frame");
                frames
                    .entry(sub)
                    .or_default()
                    .push((stamp, payload.to_vec()));
                during_run += 1;
            }
            Ok(Message::Text(t)) => panic!("unexpected status while subscribed: {t}"),
            Ok(Message::Close(_)) | Err(_) => break,
            Ok(_) => {}
        }
    }
    assert!(during_run > 0);
    let v = summary(run);
    assert_eq!(v["messages"]["lost"], 0, "{}", v["messages"]);

    // Telemetry: decodes, finite, in order, stamped on the wall clock in increasing order.
    let tele = &frames[&7];
    assert!(tele.len() > 1000, "{} telemetry samples", tele.len());
    let now_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    let decoded: Vec<ControllerTelemetry> = tele
        .iter()
        .map(|(_, p)| ControllerTelemetry::from_cdr(p).expect("CDR of ControllerTelemetry"))
        .collect();
    for w in tele.windows(2) {
        assert!(w[1].0 > w[0].0, "timestamps must increase");
    }
    assert!(
        tele.iter()
            .all(|(t, _)| t.abs_diff(now_ns) < 600_000_000_000)
    );
    for w in decoded.windows(2) {
        assert!(w[1].header.seq > w[0].header.seq);
    }
    assert!(decoded.iter().all(|t| t.all_finite()));
    assert!(
        decoded
            .iter()
            .all(|t| t.role == telerehab_io::wire::role::PATIENT)
    );
    let states: Vec<DeviceState> = frames[&9]
        .iter()
        .map(|(_, p)| DeviceState::from_cdr(p).expect("CDR of DeviceState"))
        .collect();
    assert!(states.len() > 1000);
    assert!(states.iter().all(|s| s.all_finite() && s.dof == 1));
    // The patient moves in the simulation: the live view shows motion, not zeros.
    assert!(states.iter().any(|s| s.xdot[0].abs() > 1e-3));

    // The live view advertises exactly the recorded file's channels: same topics, message
    // encoding, schema names and schema texts (a service logged but not served, or served
    // with another schema, fails here).
    let log_path = Path::new(v["log_path"].as_str().unwrap());
    let file = std::fs::read(log_path).unwrap();
    let mcap_summary = mcap::Summary::read(&file)
        .unwrap()
        .expect("a summary section");
    let recorded: BTreeMap<String, (String, String, String)> = mcap_summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().expect("a schema");
            (
                c.topic.clone(),
                (
                    c.message_encoding.clone(),
                    s.name.clone(),
                    String::from_utf8_lossy(&s.data).into_owned(),
                ),
            )
        })
        .collect();
    let served: BTreeMap<String, (String, String, String)> = channels
        .iter()
        .map(|(t, c)| {
            (
                t.clone(),
                (
                    c["encoding"].as_str().unwrap().to_string(),
                    c["schemaName"].as_str().unwrap().to_string(),
                    c["schema"].as_str().unwrap().to_string(),
                ),
            )
        })
        .collect();
    assert_eq!(served, recorded);

    // The live view and the recorded file carry the same bytes for the same message.
    let log = read_log(log_path).unwrap();
    let logged: BTreeMap<u32, &Vec<u8>> = log.topics[&tele_topic]
        .iter()
        .map(|m| (m.sequence, &m.data))
        .collect();
    for (t, (_, payload)) in decoded.iter().zip(tele) {
        assert_eq!(
            Some(&payload),
            logged.get(&(t.header.seq as u32)),
            "seq {}",
            t.header.seq
        );
    }

    // The summary accounts for the viewer: every queued frame sent or dropped.
    let live = &v["live"];
    assert_eq!(live["viewers"], 1, "{live}");
    assert_eq!(live["gaps"], 0, "{live}");
    assert!(live["received"].as_u64().unwrap() >= v["messages"]["logged"].as_u64().unwrap());
    let pv = &live["per_viewer"][0];
    assert_eq!(pv["subscriptions"], 2);
    let (queued, sent, dropped) = (
        pv["queued"].as_u64().unwrap(),
        pv["sent"].as_u64().unwrap(),
        pv["dropped"].as_u64().unwrap(),
    );
    assert_eq!(queued, sent + dropped, "{pv}");
    assert!(during_run as u64 <= sent);
    assert!(live["url"].as_str().unwrap().ends_with(&format!(":{port}")));
}

#[test]
fn a_viewer_that_never_reads_does_not_stall_the_session_and_its_drops_are_counted() {
    let name = unique("livestall");
    let out = out_dir(&name);
    let port = free_port();
    let run = live_session(&name, &out, 3.0, port);
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();

    // A client that does not speak the Foxglove protocol is refused at the handshake.
    match connect(addr, None) {
        Err(tungstenite::Error::Http(resp)) => assert_eq!(resp.status(), 400),
        Err(e) => panic!("expected HTTP 400, got {e}"),
        Ok(_) => panic!("a client without the subprotocol was accepted"),
    }

    let mut ws = connect(addr, Some(SUBPROTOCOL)).expect("handshake");
    let channels = hello(&mut ws, &name);
    let all: Vec<(u32, u64)> = channels
        .values()
        .enumerate()
        .map(|(i, c)| (i as u32, c["id"].as_u64().unwrap()))
        .collect();
    subscribe(&mut ws, &all);
    // ... and never reads again while the session runs.
    let v = summary(run);
    drop(ws);

    let m = &v["messages"];
    assert_eq!(m["lost"], 0, "{m}");
    assert_eq!(m["gaps"], 0, "{m}");
    assert_eq!(m["published"], m["logged"], "{m}");
    let live = &v["live"];
    assert_eq!(live["viewers"], 1, "{live}");
    // The feed did not wait for the viewer either: it missed nothing of the session (a
    // feed that blocked on the stalled socket would overflow its subscriber buffers).
    assert_eq!(live["gaps"], 0, "{live}");
    assert!(live["received"].as_u64().unwrap() >= m["logged"].as_u64().unwrap());
    let dropped = live["dropped"].as_u64().unwrap();
    assert!(
        dropped > 0,
        "a viewer that never reads must lose frames: {live}"
    );
    let pv = &live["per_viewer"][0];
    assert_eq!(pv["subscriptions"].as_u64().unwrap() as usize, all.len());
    assert_eq!(
        pv["queued"].as_u64().unwrap(),
        pv["sent"].as_u64().unwrap() + pv["dropped"].as_u64().unwrap(),
        "{pv}"
    );
    // The person reading the summary sees it.
    let text = telerehab_io::session::format_summary(&v);
    assert!(
        text.contains("1 viewer,") && text.contains(&format!("{dropped} dropped")),
        "{text}"
    );
}

/// The shipped Foxglove layout (`docs/foxglove/session-layout.json`) plots fields that
/// exist: every message path names a topic the live view (and the log) of the default
/// session has, and a field of its schema, with the array index in range.
#[test]
fn the_shipped_layout_plots_fields_the_live_view_serves() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/foxglove/session-layout.json");
    let layout: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let session = telerehab_io::session::SessionConfig::default_sim()
        .session
        .name;
    let n = ServiceNames::new(&session);
    let mut schemas: BTreeMap<String, String> = BTreeMap::new();
    schemas.insert(n.device_state("patient"), DeviceState::ros2msg_schema());
    schemas.insert(n.device_command("patient"), DeviceCommand::ros2msg_schema());
    for site in ["patient", "therapist"] {
        schemas.insert(n.link(site), SitePacket::ros2msg_schema());
        schemas.insert(n.telemetry(site), ControllerTelemetry::ros2msg_schema());
        schemas.insert(n.events(site), WatchdogEvent::ros2msg_schema());
    }
    let mut paths: Vec<String> = Vec::new();
    let mut topics: Vec<String> = Vec::new();
    for (id, panel) in layout["configById"].as_object().unwrap() {
        for p in panel["paths"].as_array().into_iter().flatten() {
            paths.push(p["value"].as_str().unwrap().to_string());
        }
        if let Some(t) = panel["topicPath"].as_str() {
            topics.push(t.to_string());
        }
        assert!(
            layout.to_string().contains(&format!("\"{id}\"")),
            "{id} is placed"
        );
    }
    for t in &topics {
        assert!(schemas.contains_key(t), "layout topic {t} is not served");
    }
    for p in &paths {
        let (topic, field) = p.split_once('.').unwrap();
        let schema = schemas
            .get(topic)
            .unwrap_or_else(|| panic!("{p}: topic {topic} is not served"));
        let (name, index) = match field.split_once('[') {
            Some((name, rest)) => (
                name,
                Some(rest.trim_end_matches(']').parse::<usize>().unwrap()),
            ),
            None => (field, None),
        };
        let fields = telerehab_io::logger::read::schema_fields(schema).unwrap();
        let (ty, _) = fields
            .iter()
            .find(|(_, f)| f == name)
            .unwrap_or_else(|| panic!("{p}: no field {name} in {topic}"));
        match (ty.split_once('['), index) {
            (Some((_, len)), Some(i)) => {
                let len: usize = len.trim_end_matches(']').parse().unwrap();
                assert!(i < len, "{p}: index {i} out of {len}");
            }
            (None, None) => {}
            _ => panic!("{p}: array index does not match the type {ty}"),
        }
    }
    // It shows what a researcher watches: velocity, the three forces, damping, energies,
    // watchdog state and events.
    for wanted in [
        format!("{}.xdot[0]", n.device_state("patient")),
        format!("{}.force_in[0]", n.telemetry("therapist")),
        format!("{}.force_in[0]", n.telemetry("patient")),
        format!("{}.force_out[0]", n.telemetry("patient")),
        format!("{}.alpha", n.telemetry("patient")),
        format!("{}.observed_energy", n.telemetry("patient")),
        format!("{}.watchdog", n.telemetry("patient")),
    ] {
        assert!(paths.contains(&wanted), "the layout lacks {wanted}");
    }
    assert!(topics.contains(&n.events("patient")));
}

/// The server on its own, fed by a publisher in this process: subscribe, receive, and
/// requests it refuses answered by a `status` warning rather than silence or a dropped
/// connection.
#[test]
fn the_server_serves_one_publisher_and_answers_bad_requests_with_a_status() {
    use telerehab_io::live::{LiveOptions, LiveServer};
    use telerehab_io::transport::{WirePublisher, node};
    let name = unique("liveunit");
    let server = LiveServer::start(&LiveOptions {
        session: name.clone(),
        device_sites: vec!["patient".into()],
        addr: "127.0.0.1:0".parse().unwrap(),
    })
    .unwrap();
    let n = ServiceNames::new(&name);
    let pnode = node("live-test-pub").unwrap();
    let mut publ = WirePublisher::<ControllerTelemetry>::new(
        &pnode,
        &n.telemetry("patient"),
        telerehab_io::wire::session_id(&name),
    )
    .unwrap();

    let mut ws = connect(server.local_addr(), Some(SUBPROTOCOL)).unwrap();
    let channels = hello(&mut ws, &name);
    let tele = channels[&n.telemetry("patient")]["id"].as_u64().unwrap();
    let send =
        |ws: &mut WebSocket<TcpStream>, v: Value| ws.send(Message::text(v.to_string())).unwrap();
    send(
        &mut ws,
        serde_json::json!({"op": "subscribe", "subscriptions": [{"id": 3, "channelId": 999}]}),
    );
    let st = read_json(&mut ws);
    assert_eq!(st["op"], "status");
    assert_eq!(st["level"], 1);
    assert!(
        st["message"].as_str().unwrap().contains("channel 999"),
        "{st}"
    );
    send(
        &mut ws,
        serde_json::json!({"op": "getParameters", "parameterNames": []}),
    );
    let st = read_json(&mut ws);
    assert!(
        st["message"].as_str().unwrap().contains("getParameters"),
        "{st}"
    );
    subscribe(&mut ws, &[(3, tele)]);
    // The same subscription id again is refused.
    subscribe(&mut ws, &[(3, tele + 1)]);
    let st = read_json(&mut ws);
    assert!(
        st["message"].as_str().unwrap().contains("already in use"),
        "{st}"
    );

    // Published until the viewer has received 50 (the subscription takes effect
    // asynchronously; the bound keeps the loop finite).
    let mut got: Vec<(u64, ControllerTelemetry)> = Vec::new();
    let mut i = 0u64;
    while got.len() < 50 {
        assert!(i < 100_000, "no samples arrived");
        let t = ControllerTelemetry {
            iteration: i,
            alpha: 0.5 * i as f64,
            ..Default::default()
        };
        publ.publish(&t).unwrap();
        i += 1;
        std::thread::sleep(Duration::from_millis(1));
        ws.get_mut().set_nonblocking(true).unwrap();
        while let Ok(m) = ws.read() {
            if let Message::Binary(b) = m {
                let (sub, stamp, p) = parse_message_data(&b).unwrap();
                assert_eq!(sub, 3);
                got.push((stamp, ControllerTelemetry::from_cdr(p).unwrap()));
            }
        }
        ws.get_mut().set_nonblocking(false).unwrap();
    }
    for w in got.windows(2) {
        assert!(w[1].0 > w[0].0);
        // Consecutive: nothing is dropped for a viewer that keeps up.
        assert_eq!(w[1].1.iteration, w[0].1.iteration + 1);
        assert_eq!(w[1].1.alpha, 0.5 * w[1].1.iteration as f64);
    }
    drop(ws);
    let stats = server.stop();
    assert_eq!(stats.viewers, 1);
    assert_eq!(stats.gaps, 0);
    assert!(stats.received >= got.len() as u64);
}

/// `telerehab daemon CONFIG --live ADDR`: a daemon on its own (here with a simulated
/// device and no peer) serves its site live, and reports its viewers when stopped.
#[test]
fn a_daemon_on_its_own_serves_its_site_live() {
    let name = unique("livedaemon");
    let out = out_dir(&name);
    let cfg = out.join("patient.toml");
    std::fs::write(&cfg, format!("session = \"{name}\"\nrole = \"patient\"\n")).unwrap();
    let port = free_port();
    let _dev = spawn_device(&name);
    let daemon = Guard::spawn(
        Command::new(telerehab())
            .arg("daemon")
            .arg(&cfg)
            .args(["--live", &format!("127.0.0.1:{port}")])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped()),
    );
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let mut ws = connect(addr, Some(SUBPROTOCOL)).expect("handshake");
    let channels = hello(&mut ws, &name);
    let n = ServiceNames::new(&name);
    assert!(channels.contains_key(&n.device_state("patient")));
    assert!(channels.contains_key(&n.telemetry("patient")));
    let tele = channels[&n.telemetry("patient")]["id"].as_u64().unwrap();
    subscribe(&mut ws, &[(1, tele)]);
    let mut got: Vec<ControllerTelemetry> = Vec::new();
    while got.len() < 200 {
        match ws.read().expect("frames while the daemon runs") {
            Message::Binary(b) => {
                let (_, _, p) = parse_message_data(&b).unwrap();
                got.push(ControllerTelemetry::from_cdr(p).unwrap());
            }
            Message::Text(t) => panic!("unexpected status: {t}"),
            _ => {}
        }
    }
    assert!(got.iter().all(|t| t.all_finite()));
    for w in got.windows(2) {
        assert!(w[1].header.seq > w[0].header.seq);
    }
    daemon.signal(Signal::Terminate);
    let o = daemon.wait_output(Duration::from_secs(30));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains(&format!("live view on ws://127.0.0.1:{port}"))
            && err.contains(&format!("live view ws://127.0.0.1:{port}: 1 viewer,")),
        "{err}"
    );
}

/// `--live` errors are one line naming the flag: a bad address is a usage error (2), an
/// address already taken a run-time failure (1), and neither starts a session.
#[test]
fn live_errors_name_the_flag_and_use_the_documented_codes() {
    let out = out_dir(&unique("liveerr"));
    let o = Command::new(telerehab())
        .args(["session", "--sim", "--duration", "1", "--live", "nonsense"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.starts_with("telerehab: error: --live: `nonsense` is not an address HOST:PORT"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");

    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let o = Command::new(telerehab())
        .args(["session", "--sim", "--duration", "1"])
        .args(["--live", &format!("127.0.0.1:{port}")])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "telerehab: error: --live: cannot listen on 127.0.0.1:{port}"
        )),
        "{err}"
    );
    assert!(!out.join("pids.json").exists(), "no process was started");
}
