//! An MCAP file written by the simulator is read back and its messages decoded.

use std::io::Cursor;

use invdyn_sim::McapLog;

#[test]
fn mcap_round_trip() {
    let mut log = McapLog::new(Cursor::new(Vec::new())).unwrap();
    let desired = log.add_channel("/desired", &["q", "qd", "qdd"]).unwrap();
    let torque = log.add_channel("/command", &["tau"]).unwrap();
    for k in 0..100 {
        let t = k as f64 * 1e-3;
        let q = [t, 2.0 * t, f64::NAN];
        log.write(
            desired,
            t,
            &[&q, &[1.0, 2.0, 3.0], &[0.1 + t, -1e-300, 1e300]],
        )
        .unwrap();
        log.write(torque, t, &[&[k as f64]]).unwrap();
    }
    assert!(log.write(torque, 0.0, &[&[1.0], &[2.0]]).is_err());
    assert_eq!(log.messages(), 200);
    // Finish into a buffer we can read: re-create over a shared Vec.
    let mut buf = Vec::new();
    {
        let mut log = McapLog::new(Cursor::new(&mut buf)).unwrap();
        let c = log.add_channel("/desired", &["q", "qd", "qdd"]).unwrap();
        for k in 0..100 {
            let t = k as f64 * 1e-3;
            log.write(
                c,
                t,
                &[
                    &[t, 2.0 * t, f64::NAN],
                    &[1.0, 2.0, 3.0],
                    &[0.1 + t, -1e-300, 1e300],
                ],
            )
            .unwrap();
        }
        log.finish().unwrap();
    }
    // Chunks are zstd-compressed: the summary's chunk indexes say so, and the messages
    // take far less room than their JSON.
    let summary = mcap::Summary::read(&buf).unwrap().unwrap();
    assert!(!summary.chunk_indexes.is_empty());
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd" && c.compressed_size < c.uncompressed_size),
        "{:?}",
        summary.chunk_indexes
    );
    let mut n = 0;
    for msg in mcap::MessageStream::new(&buf).unwrap() {
        let msg = msg.unwrap();
        assert_eq!(msg.channel.topic, "/desired");
        assert_eq!(msg.channel.message_encoding, "json");
        let schema = msg.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "jsonschema");
        let s: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
        assert!(s["properties"]["qdd"].is_object());
        let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
        let t = n as f64 * 1e-3;
        assert_eq!(v["t"].as_f64().unwrap(), t);
        assert_eq!(v["q"][1].as_f64().unwrap(), 2.0 * t);
        assert!(v["q"][2].is_null(), "NaN is written as null");
        assert_eq!(
            v["qdd"][0].as_f64().unwrap(),
            0.1 + t,
            "numbers round-trip exactly"
        );
        assert_eq!(v["qdd"][1].as_f64().unwrap(), -1e-300);
        assert_eq!(msg.log_time, (t * 1e9).round() as u64);
        n += 1;
    }
    assert_eq!(n, 100);
}
