//! Writing texture files as a bake does: buffered, in bands at their places from several
//! threads, writeback started as it goes.

use std::fs::File;
use std::io::{BufWriter, Write};

/// Buffer of every staged file's writer.
pub const WRITE_BUFFER: usize = 1 << 20;

/// Where a streamed writer puts its bytes: a file being staged, or memory (tests).
pub trait Sink: Write + Send {
    /// Start writing what has been written so far back to disk, without waiting for it.
    /// Renaming a new file over an old one makes ext4 flush the new file first (its
    /// `auto_da_alloc` guard against empty files after a crash); started while the rest is
    /// still being computed, that flush overlaps the work instead of following it.
    fn start_writeback(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Sink for Vec<u8> {}

/// In memory with a position (the KTX2 writer returns to its header).
impl Sink for std::io::Cursor<Vec<u8>> {}

/// A file owned or borrowed (a borrowed one is shared with positional writers).
impl<F: Write + Send + std::borrow::Borrow<File>> Sink for BufWriter<F> {
    fn start_writeback(&mut self) -> std::io::Result<()> {
        self.flush()?;
        // Length 0: from the offset to the end of the file.
        start_writeback(self.get_ref().borrow(), 0, 0)
    }
}

/// Queue `len` bytes of `file` from `offset` for writeback without waiting (see
/// [`Sink::start_writeback`]); a no-op where the OS has no such call.
pub fn start_writeback(file: &File, offset: u64, len: u64) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        // SAFETY: a valid open descriptor; SYNC_FILE_RANGE_WRITE only queues writeback of the
        // dirty pages in the range and does not wait.
        let rc = unsafe {
            libc::sync_file_range(
                file.as_raw_fd(),
                offset as libc::off64_t,
                len as libc::off64_t,
                libc::SYNC_FILE_RANGE_WRITE,
            )
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (file, offset, len);
    Ok(())
}

/// Write all of `buf` at `offset` in `file`, leaving its cursor alone: threads write their
/// parts of one file side by side, in any order.
pub fn write_all_at(file: &File, buf: &[u8], offset: u64) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        std::os::unix::fs::FileExt::write_all_at(file, buf, offset)
    }
    #[cfg(windows)]
    {
        let (mut buf, mut offset) = (buf, offset);
        while !buf.is_empty() {
            match std::os::windows::fs::FileExt::seek_write(file, buf, offset) {
                Ok(0) => return Err(std::io::ErrorKind::WriteZero.into()),
                Ok(n) => {
                    buf = &buf[n..];
                    offset += n as u64;
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

/// Write `bytes` at `offset` in the staged `file` of `path` (which errors name) and queue
/// them for writeback: a band written at its place while others are still being made.
pub fn write_band_at(
    (path, file): (&std::path::Path, &File),
    bytes: &[u8],
    offset: u64,
) -> lean_core::Result<()> {
    write_all_at(file, bytes, offset)
        .and_then(|()| start_writeback(file, offset, bytes.len() as u64))
        .map_err(|e| lean_core::Error::Io(e).with_path(path))
}

/// Fill `buf` from `offset` in `file`, leaving its cursor alone.
pub fn read_exact_at(file: &File, buf: &mut [u8], offset: u64) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        std::os::unix::fs::FileExt::read_exact_at(file, buf, offset)
    }
    #[cfg(windows)]
    {
        let (mut buf, mut offset) = (buf, offset);
        while !buf.is_empty() {
            match std::os::windows::fs::FileExt::seek_read(file, buf, offset) {
                Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
                Ok(n) => {
                    buf = &mut buf[n..];
                    offset += n as u64;
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

/// Open `path` for reading, if it is a regular file (symbolic links followed). A FIFO, a
/// device or a socket is refused without blocking on it (the open itself does not wait for
/// a writer) and without reading a byte: `unreadable`, naming the file. Returns the file and
/// its length.
pub fn open_regular(path: &std::path::Path) -> lean_core::Result<(File, u64)> {
    use lean_core::Error;
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // Opening a FIFO for reading waits for a writer unless non-blocking; a regular
        // file ignores the flag.
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options
        .open(path)
        .map_err(|e| Error::Io(e).with_path(path))?;
    let meta = file.metadata().map_err(|e| Error::Io(e).with_path(path))?;
    if !meta.is_file() {
        return Err(Error::input(
            "unreadable",
            "not a regular file (a FIFO, device, socket or folder): refused without reading it",
        )
        .with_path(path));
    }
    Ok((file, meta.len()))
}

/// Read the first `len` bytes of `file` (fewer if it ends first).
pub fn read_head(file: &mut File, len: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut head = Vec::with_capacity(len.min(1 << 20) as usize);
    std::io::Read::take(&mut *file, len).read_to_end(&mut head)?;
    Ok(head)
}
