//! Video files through the `ffmpeg` and `ffprobe` programs, frames piped raw: 16-bit RGB
//! out of a decoder, 8-bit RGB into an encoder. The programs run in their own process
//! group, so that Ctrl-C at the terminal reaches warpgraph alone and the batch decides how
//! to stop; an encoder writes a temporary beside its target, renamed over it only once the
//! file is complete.

use std::io::{Read, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::thread::JoinHandle;

use warpgraph_files::StagedFile;

/// What `ffprobe` says of a video's first video stream.
#[derive(Clone, Debug)]
pub struct VideoInfo {
    pub width: u32,
    pub height: u32,
    /// As ffmpeg writes it (`30000/1001`), passed on to an encoder unchanged.
    pub rate: String,
    pub frames: u64,
}

/// The error for a program that is not installed.
fn missing(program: &str, what: &str) -> String {
    format!(
        "{what} needs the `{program}` program (part of FFmpeg), which was not found on PATH; \
         install FFmpeg (Debian and Ubuntu: `apt install ffmpeg`) or convert the video to \
         numbered images first"
    )
}

fn spawn(mut command: Command, program: &str, what: &str) -> Result<Child, String> {
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        command.process_group(0);
    }
    command.spawn().map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => missing(program, what),
        _ => format!("{what}: cannot start `{program}`: {e}"),
    })
}

/// `file:` in front, so that a name like `concat:a|b` or `http://...` is never read as
/// anything but a file.
fn file_url(path: &Path) -> std::ffi::OsString {
    let mut url = std::ffi::OsString::from("file:");
    url.push(warpgraph_files::paths::absolute(path));
    url
}

/// A running `ffmpeg`, its standard error read on a thread (so that a chatty program never
/// blocks on a full pipe) for the error messages.
struct Program {
    child: Child,
    stderr: Option<JoinHandle<String>>,
    /// The file it works on, for messages.
    label: String,
    /// Listed for killing on a signal (it writes a temporary).
    listed: bool,
}

impl Program {
    /// `writes`: it writes a temporary, so a signal that ends warpgraph ends it first.
    fn new(mut child: Child, label: String, writes: bool) -> Program {
        if writes {
            warpgraph_files::cleanup::list_child(child.id());
        }
        let stderr = child.stderr.take().map(|mut stderr| {
            std::thread::spawn(move || {
                let mut text = String::new();
                let _ = stderr.read_to_string(&mut text);
                text
            })
        });
        Program {
            child,
            stderr,
            label,
            listed: writes,
        }
    }

    fn unlist(&mut self) {
        if std::mem::take(&mut self.listed) {
            warpgraph_files::cleanup::unlist_child(self.child.id());
        }
    }

    /// Waits until it has ended, without reaping it: while it is listed for killing on a
    /// signal, its PID must stay its own, not be recycled for another process.
    #[cfg(unix)]
    fn wait_unreaped(&self) {
        loop {
            // SAFETY: a zeroed siginfo_t is a valid output buffer for waitid.
            let mut info: libc::siginfo_t = unsafe { std::mem::zeroed() };
            // SAFETY: waits for our own child; WNOWAIT leaves it a zombie, to be reaped by
            // `Child::wait` after it is unlisted.
            let waited = unsafe {
                libc::waitid(
                    libc::P_PID,
                    self.child.id() as libc::id_t,
                    &mut info,
                    libc::WEXITED | libc::WNOWAIT,
                )
            };
            if waited == 0
                || std::io::Error::last_os_error().kind() != std::io::ErrorKind::Interrupted
            {
                return;
            }
        }
    }

    /// Takes it off the kill list once it has ended, then reaps it: in that order, so that a
    /// signal arriving in between never kills a recycled PID.
    fn end(&mut self) -> std::io::Result<std::process::ExitStatus> {
        #[cfg(unix)]
        if self.listed {
            self.wait_unreaped();
        }
        self.unlist();
        self.child.wait()
    }

    /// Waits for it to end; an error with the last lines it printed if it failed.
    fn wait(&mut self, what: &str) -> Result<(), String> {
        let status = self.end().map_err(|e| e.to_string())?;
        let text = self
            .stderr
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        if status.success() {
            Ok(())
        } else {
            Err(format!(
                "{}: ffmpeg {what}: {}",
                self.label,
                last_lines(&text)
            ))
        }
    }
}

impl Drop for Program {
    /// Ends a program still running (a reader or writer given up half-way).
    fn drop(&mut self) {
        // Not reaped yet, its PID is still its own: SIGKILL reaches it, or nothing if it
        // already ended (std does not signal a child it has reaped).
        let _ = self.child.kill();
        let _ = self.end();
    }
}

fn last_lines(text: &str) -> String {
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    lines[lines.len().saturating_sub(3)..].join("; ")
}

/// Whether the `ffmpeg` program runs, checked before a batch that writes a video starts.
pub fn check_encoder(target: &Path) -> Result<(), String> {
    let mut command = Command::new("ffmpeg");
    command
        .arg("-version")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    let what = format!("writing {}", target.display());
    let status = spawn(command, "ffmpeg", &what)?
        .wait()
        .map_err(|e| format!("{what}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{what}: `ffmpeg -version` fails"))
    }
}

pub fn probe(path: &Path) -> Result<VideoInfo, String> {
    let what = format!("reading {}", path.display());
    let mut command = Command::new("ffprobe");
    command
        .args(["-v", "error", "-select_streams", "v:0", "-count_packets"])
        .args([
            "-show_entries",
            "stream=width,height,avg_frame_rate,r_frame_rate,nb_read_packets",
            "-of",
            "json",
        ])
        .arg(file_url(path))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let child = spawn(command, "ffprobe", &what)?;
    let output = child
        .wait_with_output()
        .map_err(|e| format!("{what}: {e}"))?;
    if !output.status.success() {
        return Err(format!(
            "{}: ffprobe cannot read it: {}",
            path.display(),
            last_lines(&String::from_utf8_lossy(&output.stderr))
        ));
    }
    let json: serde_json::Value = serde_json::from_slice(&output.stdout)
        .map_err(|e| format!("{}: ffprobe's answer is not JSON: {e}", path.display()))?;
    let stream = json["streams"]
        .get(0)
        .ok_or_else(|| format!("{}: has no video stream", path.display()))?;
    let number = |key: &str| -> Option<u64> {
        let v = &stream[key];
        v.as_u64().or_else(|| v.as_str()?.parse().ok())
    };
    let (width, height) = match (number("width"), number("height")) {
        (Some(w), Some(h)) if w > 0 && h > 0 && w <= 65535 && h <= 65535 => (w as u32, h as u32),
        _ => return Err(format!("{}: ffprobe gives no frame size", path.display())),
    };
    let rate = [
        stream["avg_frame_rate"].as_str(),
        stream["r_frame_rate"].as_str(),
    ]
    .into_iter()
    .flatten()
    .find(|r| parse_rate(r).is_some())
    .unwrap_or("24")
    .to_string();
    let frames = number("nb_read_packets").unwrap_or(0);
    if frames == 0 {
        return Err(format!("{}: the video has no frames", path.display()));
    }
    Ok(VideoInfo {
        width,
        height,
        rate,
        frames,
    })
}

/// `30000/1001` or `24`: frames a second, if positive and finite.
pub fn parse_rate(text: &str) -> Option<f64> {
    let value = match text.split_once('/') {
        Some((a, b)) => a.trim().parse::<f64>().ok()? / b.trim().parse::<f64>().ok()?,
        None => text.trim().parse().ok()?,
    };
    (value.is_finite() && value > 0.0 && value <= 1000.0).then_some(value)
}

/// A video's frames, decoded one at a time.
pub struct VideoReader {
    program: Program,
    stdout: ChildStdout,
    pub info: VideoInfo,
}

impl VideoReader {
    pub fn open(path: &Path, info: &VideoInfo) -> Result<VideoReader, String> {
        let what = format!("reading {}", path.display());
        let mut command = Command::new("ffmpeg");
        command
            .args(["-nostdin", "-v", "error", "-i"])
            .arg(file_url(path))
            .args([
                "-map", "0:v:0", "-f", "rawvideo", "-pix_fmt", "rgb48le", "pipe:1",
            ])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = spawn(command, "ffmpeg", &what)?;
        let stdout = child.stdout.take().expect("piped");
        Ok(VideoReader {
            program: Program::new(child, path.display().to_string(), false),
            stdout,
            info: info.clone(),
        })
    }

    /// The next frame's RGB values (16 bits each, little-endian), or `None` after the last.
    pub fn next_frame(&mut self) -> Result<Option<Vec<u8>>, String> {
        let values = self.info.width as usize * self.info.height as usize * 3;
        let mut bytes = vec![0u8; values * 2];
        let mut filled = 0;
        while filled < bytes.len() {
            match self.stdout.read(&mut bytes[filled..]) {
                Ok(0) => break,
                Ok(n) => filled += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(format!("{}: {e}", self.program.label)),
            }
        }
        if filled == 0 {
            self.program.wait("failed")?;
            return Ok(None);
        }
        if filled < bytes.len() {
            return Err(format!(
                "{}: the last frame is incomplete ({filled} of {} bytes)",
                self.program.label,
                bytes.len()
            ));
        }
        Ok(Some(bytes))
    }
}

/// A video file being encoded, frame by frame.
pub struct VideoWriter {
    // Declared before `program`, so that the encoder's input closes before it is stopped.
    stdin: Option<ChildStdin>,
    program: Program,
    staged: Option<StagedFile>,
    size: (u32, u32),
}

impl VideoWriter {
    /// Starts an encoder for frames of `width` x `height` at `rate` frames a second: H.264
    /// in the target's container (`.mp4`, `.mov`, `.mkv`), odd sizes padded to even.
    pub fn create(
        target: &Path,
        width: u32,
        height: u32,
        rate: &str,
    ) -> Result<VideoWriter, String> {
        let label = target.display().to_string();
        let what = format!("writing {label}");
        let staged = StagedFile::new(target).map_err(|e| e.to_string())?;
        let mut command = Command::new("ffmpeg");
        command
            .args([
                "-nostdin", "-v", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
            ])
            .args([
                "-s",
                &format!("{width}x{height}"),
                "-r",
                rate,
                "-i",
                "pipe:0",
            ])
            .args(["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"])
            .args(["-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "18"]);
        let ext = target
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        if ext == "mp4" || ext == "mov" {
            command.args(["-movflags", "+faststart"]);
        }
        command
            .arg(file_url(staged.path()))
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        let mut child = spawn(command, "ffmpeg", &what)?;
        let stdin = child.stdin.take();
        Ok(VideoWriter {
            stdin,
            program: Program::new(child, label, true),
            staged: Some(staged),
            size: (width, height),
        })
    }

    /// Appends a frame of 8-bit RGB bytes.
    pub fn push(&mut self, rgb: &[u8], width: u32, height: u32) -> Result<(), String> {
        if (width, height) != self.size {
            return Err(format!(
                "{}: a {width}x{height} frame in a {}x{} video (every frame of a video has one size)",
                self.program.label, self.size.0, self.size.1
            ));
        }
        let stdin = self.stdin.as_mut().expect("open until finished");
        if let Err(e) = stdin.write_all(rgb) {
            self.stdin = None;
            self.program.wait(&format!("stopped ({e})"))?;
            return Err(format!("{}: ffmpeg stopped ({e})", self.program.label));
        }
        Ok(())
    }

    /// Ends the stream and puts the finished file in place.
    pub fn finish(mut self) -> Result<(), String> {
        drop(self.stdin.take());
        self.program.wait("failed")?;
        self.staged
            .take()
            .expect("committed once")
            .commit()
            .map_err(|e| e.to_string())
    }
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    /// The state letter of a process in /proc (`Z` for a zombie), if it exists.
    fn state_of(pid: u32) -> Option<char> {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
        stat.rsplit(')').next()?.trim().chars().next()
    }

    #[test]
    fn a_listed_program_is_unlisted_before_its_pid_is_released() {
        let child = Command::new("true")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut program = Program::new(child, "test".to_string(), true);
        let pid = program.child.id();
        program.wait_unreaped();
        // Ended, still listed, and its PID held as a zombie: a signal now kills nothing
        // else. (Before, `Child::wait` reaped it first, and the PID could be reused while
        // the signal handler still listed it.)
        assert_eq!(state_of(pid), Some('Z'));
        program.wait("test").unwrap();
        assert_eq!(state_of(pid), None, "reaped once unlisted");
    }
}
