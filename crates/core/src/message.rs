//! Error text for people and reports: one line, bounded. A usd-core error on a full disk
//! can be hundreds of thousands of characters; printed whole it buries the cause, and in a
//! batch report it fills the disk that was already full.

/// The longest message kept, in characters; `SCENEGRAMMAR_DEBUG=1` keeps all of it.
pub const MAX_CHARS: usize = 500;

/// `text` on one line (runs of white space, newlines included, become one space), cut to
/// [`MAX_CHARS`] with a note of how much was cut, unless `SCENEGRAMMAR_DEBUG` is set.
pub fn one_line(text: &str) -> String {
    let debug = std::env::var_os("SCENEGRAMMAR_DEBUG").is_some_and(|v| !v.is_empty() && v != "0");
    clip(text, if debug { usize::MAX } else { MAX_CHARS })
}

fn clip(text: &str, max_chars: usize) -> String {
    let joined = text.split_whitespace().collect::<Vec<_>>().join(" ");
    let total = joined.chars().count();
    if total <= max_chars {
        return joined;
    }
    let kept: String = joined.chars().take(max_chars).collect();
    format!("{kept}… ({} more characters; SCENEGRAMMAR_DEBUG=1 shows them)", total - max_chars)
}

/// The end of what a child process prints on one pipe, read on a thread of its own so
/// the child never blocks on a full pipe; at most `max` bytes are kept, from a character's
/// start.
#[derive(Debug)]
pub struct Tail {
    bytes: std::sync::Arc<std::sync::Mutex<Vec<u8>>>,
    reader: Option<std::thread::JoinHandle<()>>,
}

impl Tail {
    /// Starts reading `pipe` until it ends.
    pub fn read(mut pipe: impl std::io::Read + Send + 'static, max: usize) -> Tail {
        let bytes = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let kept = std::sync::Arc::clone(&bytes);
        let reader = std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n @ 1..) = pipe.read(&mut buf) {
                let mut b = kept.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                b.extend_from_slice(&buf[..n]);
                if b.len() > max {
                    // Past any UTF-8 continuation bytes, so the tail starts with a character.
                    let cut = (b.len() - max..b.len()).find(|&i| b[i] & 0xC0 != 0x80).unwrap_or(b.len());
                    b.drain(..cut);
                }
            }
        });
        Tail { bytes, reader: Some(reader) }
    }

    /// What was read so far, which is then forgotten.
    pub fn take(&self) -> String {
        let bytes = std::mem::take(&mut *self.bytes.lock().unwrap_or_else(std::sync::PoisonError::into_inner));
        String::from_utf8_lossy(&bytes).into_owned()
    }

    /// Everything the child printed, once the pipe has ended (the child exited).
    pub fn take_all(&mut self) -> String {
        if let Some(reader) = self.reader.take() {
            let _ = reader.join();
        }
        self.take()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_text_is_joined_onto_one_line() {
        assert_eq!(clip("a.usda:  bad\n  mesh\tpoints", 500), "a.usda: bad mesh points");
    }

    #[test]
    fn long_text_is_cut_at_a_character_boundary_and_says_so() {
        let text = format!("x.usda: {}", "é".repeat(1000));
        let out = clip(&text, 20);
        assert!(out.starts_with("x.usda: éééééééééééé…"), "{out}");
        assert!(out.ends_with("(988 more characters; SCENEGRAMMAR_DEBUG=1 shows them)"), "{out}");
    }

    #[test]
    fn a_tail_keeps_the_last_bytes_at_a_character_boundary() {
        let text = format!("{}end", "é".repeat(5000));
        let mut tail = Tail::read(std::io::Cursor::new(text.into_bytes()), 10);
        // 10 bytes from the end fall inside an "é": the tail starts at the next character.
        assert_eq!(tail.take_all(), "éééend");
        assert_eq!(tail.take(), "");
    }
}
