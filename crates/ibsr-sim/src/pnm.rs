//! The end of a Netpbm image (PGM, PPM, PBM): the image decoder stops after the last pixel
//! and ignores whatever follows, so a file with data after its raster — two images
//! concatenated, a header that lies about the size — would load silently. This finds where
//! the raster ends, so that anything but whitespace after it is an error.

/// A cursor over the header's tokens: whitespace-separated, `#` comments to the line's end.
struct Header<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Header<'_> {
    fn skip_blanks_and_comments(&mut self) {
        while let Some(&b) = self.bytes.get(self.at) {
            if b == b'#' {
                while self.bytes.get(self.at).is_some_and(|&b| b != b'\n') {
                    self.at += 1;
                }
            } else if b.is_ascii_whitespace() {
                self.at += 1;
            } else {
                return;
            }
        }
    }

    /// The next unsigned decimal number, if it is one.
    fn number(&mut self) -> Option<u64> {
        self.skip_blanks_and_comments();
        let start = self.at;
        while self.bytes.get(self.at).is_some_and(u8::is_ascii_digit) {
            self.at += 1;
        }
        std::str::from_utf8(&self.bytes[start..self.at])
            .ok()?
            .parse()
            .ok()
    }
}

/// The byte offset of the first byte after the raster of the Netpbm image `bytes` (P2, P3,
/// P4, P5 or P6), or `None` if it is not one of those or its header is malformed (the
/// decoder reports that).
pub(crate) fn raster_end(bytes: &[u8]) -> Option<usize> {
    let kind = match bytes.get(..2)? {
        [b'P', k @ (b'2' | b'3' | b'4' | b'5' | b'6')] => *k,
        _ => return None,
    };
    let mut header = Header { bytes, at: 2 };
    let (width, height) = (header.number()?, header.number()?);
    let max = if kind == b'4' { 1 } else { header.number()? };
    let channels = if matches!(kind, b'3' | b'6') { 3 } else { 1 };
    let samples = width.checked_mul(height)?.checked_mul(channels)?;
    match kind {
        b'2' | b'3' => {
            // Plain (ASCII) samples: `samples` numbers, then only blanks and comments.
            for _ in 0..samples {
                header.number()?;
            }
            header.skip_blanks_and_comments();
            Some(header.at)
        }
        _ => {
            // Raw samples start after exactly one whitespace byte.
            let raster = if kind == b'4' {
                width.div_ceil(8).checked_mul(height)?
            } else {
                samples.checked_mul(if max > 255 { 2 } else { 1 })?
            };
            let start = header.at + 1;
            usize::try_from(raster).ok()?.checked_add(start)
        }
    }
}

/// Checks that the Netpbm image `bytes` ends with its last pixel (or whitespace after it);
/// the error gives the offset and the number of extra bytes. Other formats pass.
pub(crate) fn check_no_trailing_data(bytes: &[u8]) -> Result<(), String> {
    match raster_end(bytes) {
        Some(end) if end < bytes.len() && !bytes[end..].iter().all(u8::is_ascii_whitespace) => {
            Err(format!(
                "{} bytes of data after the last pixel (from byte offset {end}): the header's \
                 size does not match the file",
                bytes.len() - end
            ))
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_raster_ends_where_the_header_says() {
        assert_eq!(raster_end(b"P2 3 1 255\n0 128 255\n"), Some(21));
        assert_eq!(raster_end(b"P2\n# c\n2 1\n# m\n255\n1 2 # end\n"), Some(29));
        assert_eq!(raster_end(b"P5 2 2 255\nabcd"), Some(15));
        assert_eq!(raster_end(b"P5 2 1 65535\nabcd"), Some(17));
        assert_eq!(raster_end(b"P6 1 1 255\nrgb"), Some(14));
        assert_eq!(raster_end(b"P4 9 2\nabcd"), Some(11));
        assert_eq!(raster_end(b"\x89PNG"), None);
        assert_eq!(raster_end(b"P5 x"), None);
    }

    #[test]
    fn trailing_data_is_an_error_trailing_whitespace_is_not() {
        assert!(check_no_trailing_data(b"P5 2 1 255\nab\n").is_ok());
        assert!(check_no_trailing_data(b"P2 2 1 255\n1 2 \n\n").is_ok());
        let e = check_no_trailing_data(b"P5 2 1 255\nabXYZ").unwrap_err();
        assert!(e.contains("3 bytes") && e.contains("offset 13"), "{e}");
        assert!(check_no_trailing_data(b"P2 2 1 255\n1 2 3\n").is_err());
    }
}
