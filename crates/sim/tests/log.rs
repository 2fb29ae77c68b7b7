//! An MCAP file written by the simulator is read back and its messages decoded.

use std::io::Cursor;

use invdyn_sim::{LogCompression, McapLog};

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

/// Two runs in one log, each marked by a `run` Metadata record before its messages: the
/// mcap crate's reader finds both records through the summary's metadata index, in file
/// order, with their entries, and each lies just before its run's first message.
#[test]
fn run_segments_are_metadata_records() {
    let mut buf = Vec::new();
    {
        let mut log = McapLog::new(Cursor::new(&mut buf)).unwrap();
        let c = log.add_channel("/command", &["tau"]).unwrap();
        let mut t = 0.0;
        for (index, label) in ["PD", "LWPR RBD"].iter().enumerate() {
            log.mark_run(label, index, t).unwrap();
            for k in 0..50 {
                log.write(c, t, &[&[index as f64, k as f64]]).unwrap();
                t += 1e-3;
            }
        }
        log.write_metadata("settings", &[("robot", "puma560"), ("quick", "")])
            .unwrap();
        log.finish().unwrap();
    }
    let summary = mcap::Summary::read(&buf).unwrap().unwrap();
    let records: Vec<_> = summary
        .metadata_indexes
        .iter()
        .map(|i| (i.offset, mcap::read::metadata(&buf, i).unwrap()))
        .collect();
    let names: Vec<&str> = records.iter().map(|(_, m)| m.name.as_str()).collect();
    assert_eq!(names, ["run", "run", "settings"]);
    let entry = |i: usize, key: &str| records[i].1.metadata[key].as_str();
    assert_eq!(
        (entry(0, "label"), entry(0, "index"), entry(0, "start_s")),
        ("PD", "0", "0.0")
    );
    assert_eq!((entry(1, "label"), entry(1, "index")), ("LWPR RBD", "1"));
    // 50 steps of 1 ms summed: the start reads back as exactly the f64 written.
    let start1: f64 = entry(1, "start_s").parse().unwrap();
    assert_eq!(start1, (0..50).fold(0.0, |t: f64, _| t + 1e-3));
    assert_eq!(records[1].1.metadata.len(), 3);
    assert_eq!(entry(2, "quick"), "");
    assert!(records[0].0 < records[1].0 && records[1].0 < records[2].0);
    // Each record precedes its run's messages: the chunks before the second record hold
    // only the first run's messages (log times below its start), those after the second.
    for c in &summary.chunk_indexes {
        let (start, end) = (c.message_start_time, c.message_end_time);
        let s1 = (start1 * 1e9).round() as u64;
        if c.chunk_start_offset < records[1].0 {
            assert!(end < s1, "{c:?}");
        } else {
            assert!(start >= s1, "{c:?}");
        }
    }
}

#[test]
fn bad_metadata_is_refused() {
    let mut log = McapLog::new(Cursor::new(Vec::new())).unwrap();
    let err = |r: invdyn_sim::Result<()>| r.unwrap_err().to_string();
    assert!(err(log.write_metadata("", &[("a", "1")])).contains("must not be empty"));
    assert!(err(log.write_metadata("run", &[("", "1")])).contains("empty key"));
    assert!(
        err(log.write_metadata("run", &[("a", "1"), ("a", "2")])).contains("repeats the key `a`")
    );
    assert!(err(log.write_metadata("run", &[("name", "x")])).contains("reserved"));
    assert!(err(log.mark_run("", 0, 0.0)).contains("label"));
    assert!(err(log.mark_run("PD", 0, -1.0)).contains("at least 0"));
    assert!(err(log.mark_run("PD", 0, f64::NAN)).contains("finite"));
    // The refusals wrote nothing; a valid record with no entries is fine.
    log.write_metadata("empty", &[]).unwrap();
    log.finish().unwrap();
}

/// `LogCompression::None` stores plain chunks ("" compression), which read back the same.
#[test]
fn uncompressed_logs() {
    let mut bufs = Vec::new();
    for compression in [LogCompression::Zstd, LogCompression::None] {
        let mut buf = Vec::new();
        {
            let mut log = McapLog::with_compression(Cursor::new(&mut buf), compression).unwrap();
            let c = log.add_channel("/q", &["q"]).unwrap();
            log.mark_run("PD", 0, 0.0).unwrap();
            for k in 0..200 {
                log.write(c, k as f64 * 1e-3, &[&[k as f64, 0.5]]).unwrap();
            }
            log.finish().unwrap();
        }
        let summary = mcap::Summary::read(&buf).unwrap().unwrap();
        let want = match compression {
            LogCompression::Zstd => "zstd",
            LogCompression::None => "",
        };
        assert!(!summary.chunk_indexes.is_empty());
        for c in &summary.chunk_indexes {
            assert_eq!(c.compression, want);
            assert_eq!(
                c.compressed_size == c.uncompressed_size,
                compression == LogCompression::None
            );
        }
        assert_eq!(summary.metadata_indexes.len(), 1);
        let msgs: Vec<Vec<u8>> = mcap::MessageStream::new(&buf)
            .unwrap()
            .map(|m| m.unwrap().data.into_owned())
            .collect();
        assert_eq!(msgs.len(), 200);
        bufs.push(msgs);
    }
    assert_eq!(bufs[0], bufs[1]);
}
