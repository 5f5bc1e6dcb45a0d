//! Reading back what [`crate::log`] wrote.

use crate::error::{SimError, SimResult};
use std::collections::BTreeMap;
use std::path::Path;

/// Ink points (world x, y, z [m]) and the file's `fgil` metadata.
pub struct InkLog {
    /// Ink samples in log order.
    pub points: Vec<[f64; 3]>,
    /// The `fgil` metadata record.
    pub metadata: BTreeMap<String, String>,
}

fn f64_at(b: &[u8], off: usize) -> Option<f64> {
    b.get(off..off + 8)
        .and_then(|s| s.try_into().ok())
        .map(f64::from_le_bytes)
}

/// Reads the ink topic of an FGIL log.
pub fn read_ink(path: &Path) -> SimResult<InkLog> {
    let err = |m: String| SimError::Log {
        path: path.display().to_string(),
        message: m,
    };
    let bytes = std::fs::read(path).map_err(|e| err(format!("cannot read: {e}")))?;
    let mut points = Vec::new();
    let mut metadata = BTreeMap::new();
    for rec in
        mcap::read::LinearReader::new(&bytes).map_err(|e| err(format!("not an MCAP file: {e}")))?
    {
        match rec.map_err(|e| err(format!("corrupt or truncated MCAP: {e}")))? {
            mcap::records::Record::Metadata(m) if m.name == "fgil" => metadata = m.metadata,
            _ => {}
        }
    }
    let stream =
        mcap::MessageStream::new(&bytes).map_err(|e| err(format!("not an MCAP file: {e}")))?;
    for msg in stream {
        let msg = msg.map_err(|e| err(format!("corrupt or truncated MCAP: {e}")))?;
        if msg.channel.topic != crate::log::Topic::Ink.name() {
            continue;
        }
        // PointStamped: [4 hdr][sec][nsec][len][frame_id…][pad to 8][x][y][z]
        let d = &msg.data;
        let len = d
            .get(12..16)
            .and_then(|s| s.try_into().ok())
            .map(u32::from_le_bytes)
            .unwrap_or(0) as usize;
        let mut off = 16 + len;
        off = 4 + (off - 4).div_ceil(8) * 8;
        match (f64_at(d, off), f64_at(d, off + 8), f64_at(d, off + 16)) {
            (Some(x), Some(y), Some(z)) => points.push([x, y, z]),
            _ => return Err(err("ink message too short".into())),
        }
    }
    Ok(InkLog { points, metadata })
}

impl InkLog {
    /// Ink points in board (u, v) [m], using the board centre stored in the metadata.
    pub fn board_points(&self) -> SimResult<Vec<[f64; 2]>> {
        let get = |k: &str| -> SimResult<f64> {
            self.metadata
                .get(k)
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| SimError::Config(format!("log metadata lacks `{k}`")))
        };
        let (cx, cy) = (get("board_center_x_m")?, get("board_center_y_m")?);
        Ok(self.points.iter().map(|p| [cy - p[1], p[0] - cx]).collect())
    }
}
