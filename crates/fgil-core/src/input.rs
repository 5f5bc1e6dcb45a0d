//! Reading an input file whole, bounded: a regular file of at most the format's size.
//!
//! `std::fs::read` on a FIFO blocks until a writer appears (and a signal cannot stop it), and
//! on `/dev/zero` reads until memory runs out (issue 13). Every input FGIL reads whole goes
//! through [`read_bounded`]: it refuses what is not a regular file, a file larger than its
//! format allows, and a file that grows past that bound while it is read.

use std::io::Read;
use std::path::Path;

/// Largest weight file read [bytes]: the paper's LSTM is 28.5 MB, its MLP 3.3 MB.
pub const MAX_WEIGHTS_BYTES: u64 = 1 << 30;
/// Largest log read whole [bytes]: a 2 ms log of a minute with every topic is ~40 MB.
pub const MAX_LOG_BYTES: u64 = 4 << 30;
/// Largest URDF [bytes]: the CRANE-X7's with the pen is ~20 kB.
pub const MAX_URDF_BYTES: u64 = 64 << 20;

/// The bytes of `path`, a regular file of at most `max_bytes`; the error says why not.
pub fn read_bounded(path: &Path, max_bytes: u64) -> std::io::Result<Vec<u8>> {
    use std::io::{Error, ErrorKind};
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a directory"
        } else {
            "not a regular file (a FIFO, socket or device?)"
        };
        return Err(Error::new(ErrorKind::InvalidInput, format!("is {kind}")));
    }
    if meta.len() > max_bytes {
        return Err(Error::new(
            ErrorKind::InvalidData,
            format!(
                "is {} bytes, more than the {max_bytes} this format allows",
                meta.len()
            ),
        ));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)?
        .take(max_bytes + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max_bytes {
        return Err(Error::new(
            ErrorKind::InvalidData,
            format!("grew past the {max_bytes} bytes this format allows while being read"),
        ));
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_what_is_not_a_bounded_regular_file() {
        let e = read_bounded(Path::new("/dev/zero"), 1 << 20).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        let e = read_bounded(Path::new("/tmp"), 1 << 20).unwrap_err();
        assert!(e.to_string().contains("a directory"), "{e}");
        let dir = std::env::temp_dir().join(format!("fgil-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("big.bin");
        std::fs::write(&f, vec![0u8; 100]).unwrap();
        assert_eq!(read_bounded(&f, 100).unwrap().len(), 100);
        let e = read_bounded(&f, 99).unwrap_err();
        assert!(
            e.to_string().contains("is 100 bytes, more than the 99"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
