//! ROS 2 message definitions (`ros2msg`) and their little-endian CDR encoding.
//!
//! Only what the logs use: `sensor_msgs/msg/JointState`, `geometry_msgs/msg/WrenchStamped`,
//! `PoseStamped`, `PointStamped`, and FGIL's `fgil_msgs/msg/TickTiming`. The ROS 2 Header has
//! no `seq`. Alignment is relative to the start of the payload (after the 4-byte header).

const SEP: &str =
    "================================================================================";

fn with_deps(main: &str, deps: &[(&str, &str)]) -> String {
    let mut s = main.to_string();
    for (name, text) in deps {
        s.push_str(&format!("\n{SEP}\nMSG: {name}\n{text}"));
    }
    s
}

const TIME: (&str, &str) = ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n");
const HEADER: (&str, &str) = (
    "std_msgs/Header",
    "builtin_interfaces/Time stamp\nstring frame_id\n",
);
const VECTOR3: (&str, &str) = ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n");
const POINT: (&str, &str) = ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n");
const QUAT: (&str, &str) = (
    "geometry_msgs/Quaternion",
    "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
);

const POSE: (&str, &str) = (
    "geometry_msgs/Pose",
    "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
);
const COLOR: (&str, &str) = (
    "std_msgs/ColorRGBA",
    "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
);
const DURATION: (&str, &str) = ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec\n");
const TRANSFORM_STAMPED: (&str, &str) = (
    "geometry_msgs/TransformStamped",
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
);
const TRANSFORM: (&str, &str) = (
    "geometry_msgs/Transform",
    "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
);
/// `visualization_msgs/Marker` as ROS 2 Humble defines it (texture and mesh-file fields
/// included, written empty), so that a subscriber's own type support decodes it too.
const MARKER: &str = "std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\n\
    geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n\
    builtin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\n\
    std_msgs/ColorRGBA[] colors\nstring texture_resource\nsensor_msgs/CompressedImage texture\n\
    visualization_msgs/UVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\n\
    visualization_msgs/MeshFile mesh_file\nbool mesh_use_embedded_materials\n";
const COMPRESSED_IMAGE: (&str, &str) = (
    "sensor_msgs/CompressedImage",
    "std_msgs/Header header\nstring format\nuint8[] data\n",
);
const UV: (&str, &str) = ("visualization_msgs/UVCoordinate", "float32 u\nfloat32 v\n");
const MESH_FILE: (&str, &str) = (
    "visualization_msgs/MeshFile",
    "string filename\nuint8[] data\n",
);

/// (schema name, schema text) of every message type the logs use.
pub fn schemas() -> Vec<(&'static str, String)> {
    vec![
        (
            "tf2_msgs/msg/TFMessage",
            with_deps(
                "geometry_msgs/TransformStamped[] transforms\n",
                &[TRANSFORM_STAMPED, HEADER, TIME, TRANSFORM, VECTOR3, QUAT],
            ),
        ),
        (
            "visualization_msgs/msg/Marker",
            with_deps(
                MARKER,
                &[HEADER, TIME, POSE, POINT, QUAT, VECTOR3, COLOR, DURATION, COMPRESSED_IMAGE, UV, MESH_FILE],
            ),
        ),
        (
            "sensor_msgs/msg/JointState",
            with_deps(
                "std_msgs/Header header\n\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
                &[HEADER, TIME],
            ),
        ),
        (
            "geometry_msgs/msg/WrenchStamped",
            with_deps(
                "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n",
                &[HEADER, TIME, ("geometry_msgs/Wrench", "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n"), VECTOR3],
            ),
        ),
        (
            "geometry_msgs/msg/PoseStamped",
            with_deps(
                "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
                &[HEADER, TIME, POSE, POINT, QUAT],
            ),
        ),
        ("std_msgs/msg/String", "string data\n".to_string()),
        ("geometry_msgs/msg/PointStamped", with_deps("std_msgs/Header header\ngeometry_msgs/Point point\n", &[HEADER, TIME, POINT])),
        (
            "fgil_msgs/msg/TickTiming",
            with_deps(
                "builtin_interfaces/Time stamp\nuint64 tick\nfloat64 compute_secs\nfloat64 period_secs\nbool deadline_missed\n",
                &[TIME],
            ),
        ),
    ]
}

/// A reusable CDR encoder (little endian); its buffer is kept between messages.
#[derive(Debug, Default)]
pub struct Cdr {
    buf: Vec<u8>,
}

impl Cdr {
    /// Starts a message.
    pub fn begin(&mut self) -> &mut Self {
        self.buf.clear();
        self.buf.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
        self
    }
    fn align(&mut self, n: usize) {
        while (self.buf.len() - 4) % n != 0 {
            self.buf.push(0);
        }
    }
    /// int32.
    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// uint32.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// uint64.
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// float32.
    pub fn f32(&mut self, v: f32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// float64.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// bool.
    pub fn bool(&mut self, v: bool) -> &mut Self {
        self.buf.push(u8::from(v));
        self
    }
    /// string.
    pub fn string(&mut self, s: &str) -> &mut Self {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        self
    }
    /// string[].
    pub fn strings(&mut self, v: &[&str]) -> &mut Self {
        self.u32(v.len() as u32);
        for s in v {
            self.string(s);
        }
        self
    }
    /// float64[].
    pub fn f64s(&mut self, v: &[f64]) -> &mut Self {
        self.u32(v.len() as u32);
        if !v.is_empty() {
            self.align(8);
        }
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
        self
    }
    /// Consecutive float64 fields (a Vector3, Point or Quaternion).
    pub fn f64_fields(&mut self, v: &[f64]) -> &mut Self {
        for &x in v {
            self.f64(x);
        }
        self
    }
    /// builtin_interfaces/Time from nanoseconds.
    pub fn time(&mut self, t_ns: u64) -> &mut Self {
        self.i32((t_ns / 1_000_000_000) as i32)
            .u32((t_ns % 1_000_000_000) as u32)
    }
    /// std_msgs/Header.
    pub fn header(&mut self, t_ns: u64, frame: &str) -> &mut Self {
        self.time(t_ns).string(frame)
    }
    /// The encoded message.
    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }
}

/// A little-endian CDR decoder over one message; every read checks the bounds.
#[derive(Debug)]
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
    /// Stamps are read as seconds since this instant [ns since the Unix epoch].
    origin_ns: i64,
}

/// A message shorter than its schema says, or not little-endian CDR.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CdrError(pub String);

impl<'a> CdrReader<'a> {
    /// Starts reading `buf` (with its 4-byte encapsulation header).
    pub fn new(buf: &'a [u8]) -> Result<Self, CdrError> {
        match buf.get(..4) {
            Some([0x00, 0x01, _, _]) => Ok(Self {
                buf,
                pos: 4,
                origin_ns: 0,
            }),
            Some(h) => Err(CdrError(format!(
                "encapsulation {h:02x?} is not little-endian CDR"
            ))),
            None => Err(CdrError("message shorter than its CDR header".into())),
        }
    }
    fn take(&mut self, align: usize, n: usize) -> Result<&'a [u8], CdrError> {
        let start = 4 + (self.pos - 4).div_ceil(align) * align;
        let bytes = self.buf.get(start..start + n).ok_or_else(|| {
            CdrError(format!(
                "message ends at byte {} while reading {n} bytes at {start}",
                self.buf.len()
            ))
        })?;
        self.pos = start + n;
        Ok(bytes)
    }
    /// uint32.
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        let b = self.take(4, 4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    /// int32.
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        self.u32().map(|v| v as i32)
    }
    /// uint64.
    pub fn u64(&mut self) -> Result<u64, CdrError> {
        let b = self.take(8, 8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
    /// float64.
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        self.u64().map(f64::from_bits)
    }
    /// bool.
    pub fn bool(&mut self) -> Result<bool, CdrError> {
        Ok(self.take(1, 1)?[0] != 0)
    }
    /// string (without its NUL).
    pub fn string(&mut self) -> Result<&'a str, CdrError> {
        let n = self.u32()? as usize;
        let b = self.take(1, n)?;
        let b = b.strip_suffix(&[0]).unwrap_or(b);
        std::str::from_utf8(b).map_err(|e| CdrError(format!("string is not UTF-8: {e}")))
    }
    /// string[], appended to `out`.
    pub fn strings_into(&mut self, out: &mut Vec<String>) -> Result<(), CdrError> {
        let n = self.u32()?;
        for _ in 0..n {
            out.push(self.string()?.to_string());
        }
        Ok(())
    }
    /// float64[], appended to `out`; returns its length.
    pub fn f64s_into(&mut self, out: &mut Vec<f64>) -> Result<usize, CdrError> {
        let n = self.u32()? as usize;
        if n > 0 {
            let b = self.take(8, 8 * n)?;
            out.extend(b.chunks_exact(8).map(|c| {
                let mut a = [0u8; 8];
                a.copy_from_slice(c);
                f64::from_le_bytes(a)
            }));
        }
        Ok(n)
    }
    /// Reads stamps as seconds since `origin_ns` (a log's `log_time_origin_ns`).
    pub fn since(mut self, origin_ns: i64) -> Self {
        self.origin_ns = origin_ns;
        self
    }
    /// builtin_interfaces/Time as seconds since the origin (exact in whole nanoseconds, then
    /// `sec + nanosec · 1e-9` as ROS readers compute it).
    pub fn time_secs(&mut self) -> Result<f64, CdrError> {
        let s = self.i32()?;
        let ns = self.u32()?;
        secs_since(i64::from(s) * 1_000_000_000 + i64::from(ns), self.origin_ns)
    }
    /// std_msgs/Header: the stamp [s] (the frame id is skipped).
    pub fn header_secs(&mut self) -> Result<f64, CdrError> {
        let t = self.time_secs()?;
        self.string()?;
        Ok(t)
    }
}

/// `t_ns − origin_ns` in seconds as `sec + nanosec · 1e-9`; a stamp before the origin is an
/// error (a damaged or edited log).
pub fn secs_since(t_ns: i64, origin_ns: i64) -> Result<f64, CdrError> {
    let rel = t_ns - origin_ns;
    if rel < 0 {
        return Err(CdrError(format!(
            "stamped {t_ns} ns, before the log's origin {origin_ns} ns"
        )));
    }
    Ok((rel / 1_000_000_000) as f64 + (rel % 1_000_000_000) as f64 * 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_state_layout() {
        let mut c = Cdr::default();
        c.begin()
            .header(1_500_000_000, "")
            .strings(&["a"])
            .f64s(&[1.0])
            .f64s(&[])
            .f64s(&[]);
        let b = c.bytes();
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        assert_eq!(i32::from_le_bytes(b[4..8].try_into().unwrap()), 1);
        assert_eq!(
            u32::from_le_bytes(b[8..12].try_into().unwrap()),
            500_000_000
        );
        // frame_id "": length 1 + NUL, then name count at offset 4+9 → aligned to 12.
        assert_eq!(u32::from_le_bytes(b[12..16].try_into().unwrap()), 1);
        assert!(schemas()[0].1.contains("MSG: builtin_interfaces/Time"));
    }

    #[test]
    fn reader_inverts_the_encoder() {
        let mut c = Cdr::default();
        c.begin()
            .header(2_250_000_000, "world")
            .strings(&["j1", "j2"])
            .f64s(&[1.5, -2.0])
            .f64s(&[])
            .u64(7)
            .bool(true)
            .f64(0.25);
        let mut r = CdrReader::new(c.bytes()).unwrap();
        assert_eq!(r.header_secs().unwrap(), 2.25);
        let mut names = Vec::new();
        r.strings_into(&mut names).unwrap();
        assert_eq!(names, ["j1", "j2"]);
        let mut v = Vec::new();
        assert_eq!(r.f64s_into(&mut v).unwrap(), 2);
        assert_eq!(r.f64s_into(&mut v).unwrap(), 0);
        assert_eq!(v, [1.5, -2.0]);
        assert_eq!(r.u64().unwrap(), 7);
        assert!(r.bool().unwrap());
        assert_eq!(r.f64().unwrap(), 0.25);
        assert!(r.f64().is_err(), "reading past the end is an error");
        let short = &c.bytes()[..10];
        let mut r = CdrReader::new(short).unwrap();
        assert!(r.header_secs().is_err());
        assert!(CdrReader::new(&[1, 0]).is_err());
    }
}
