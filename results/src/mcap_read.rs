//! A bounded reader of the MCAP files the harness writes (`harness replay`): the records of the
//! data section (channels, messages, metadata, chunks compressed with zstd or not), each length
//! field checked against the bytes that back it before anything is read or allocated, and a
//! chunk's declared size capped before it is decompressed. The mcap crate's reader trusts those
//! fields (a string length or a chunk's uncompressed size becomes an allocation of that size),
//! which a corrupt or hostile file turns into an abort; its writer is still what writes the files.
//! CRCs are not checked: a corrupt chunk fails its decompression or its JSON instead.

use std::collections::BTreeMap;
use std::io::Read;

/// The MCAP magic, at the start (and the end) of a file.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// The largest chunk the reader decompresses: a step of the harness's recordings is well under a
/// megabyte.
pub const MAX_CHUNK_BYTES: u64 = 256 << 20;

/// What went wrong, and where (a byte offset into the file, or into a chunk's records).
#[derive(Debug, Clone, PartialEq)]
pub struct FormatError {
    pub offset: usize,
    pub why: String,
}

impl std::fmt::Display for FormatError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "at byte {}: {}", self.offset, self.why)
    }
}

/// A record of interest, in file order.
pub enum Item<'a> {
    Metadata {
        name: String,
        values: BTreeMap<String, String>,
    },
    Message {
        topic: &'a str,
        data: &'a [u8],
    },
}

struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
    /// Where `bytes` starts in the file (chunks' records report their chunk's offset).
    base: usize,
}

impl<'a> Cursor<'a> {
    fn error(&self, why: String) -> FormatError {
        FormatError {
            offset: self.base + self.at,
            why,
        }
    }

    fn take(&mut self, n: u64, what: &str) -> Result<&'a [u8], FormatError> {
        let left = self.bytes.len() - self.at;
        if n > left as u64 {
            return Err(self.error(format!(
                "{what} claims {n} bytes, {left} remain (was the file cut short?)"
            )));
        }
        let slice = &self.bytes[self.at..self.at + n as usize];
        self.at += n as usize;
        Ok(slice)
    }

    fn fixed<const N: usize>(&mut self, what: &str) -> Result<[u8; N], FormatError> {
        Ok(self.take(N as u64, what)?.try_into().expect("N bytes"))
    }

    fn u16(&mut self, what: &str) -> Result<u16, FormatError> {
        self.fixed(what).map(u16::from_le_bytes)
    }

    fn u32(&mut self, what: &str) -> Result<u32, FormatError> {
        self.fixed(what).map(u32::from_le_bytes)
    }

    fn u64(&mut self, what: &str) -> Result<u64, FormatError> {
        self.fixed(what).map(u64::from_le_bytes)
    }

    fn string(&mut self, what: &str) -> Result<String, FormatError> {
        let len = self.u32(what)?;
        let bytes = self.take(len as u64, what)?;
        String::from_utf8(bytes.to_vec()).map_err(|_| self.error(format!("{what} is not UTF-8")))
    }

    fn map(&mut self, what: &str) -> Result<BTreeMap<String, String>, FormatError> {
        let len = self.u32(what)?;
        let base = self.base + self.at;
        let mut inner = Cursor {
            bytes: self.take(len as u64, what)?,
            at: 0,
            base,
        };
        let mut map = BTreeMap::new();
        while inner.at < inner.bytes.len() {
            let key = inner.string(what)?;
            let value = inner.string(what)?;
            map.insert(key, value);
        }
        Ok(map)
    }
}

/// Calls `visit` with the metadata records and the messages of `bytes`, in file order.
pub fn read(
    bytes: &[u8],
    visit: &mut dyn FnMut(Item) -> Result<(), String>,
) -> Result<(), FormatError> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(FormatError {
            offset: 0,
            why: "not an MCAP file (no MCAP magic)".into(),
        });
    }
    let mut channels = BTreeMap::new();
    let mut top = Cursor {
        bytes,
        at: MAGIC.len(),
        base: 0,
    };
    records(&mut top, true, &mut channels, visit)
}

/// The records of `c` until its end, the data section's end or the footer.
fn records(
    c: &mut Cursor,
    top_level: bool,
    channels: &mut BTreeMap<u16, String>,
    visit: &mut dyn FnMut(Item) -> Result<(), String>,
) -> Result<(), FormatError> {
    while c.at < c.bytes.len() {
        if top_level && &c.bytes[c.at..] == MAGIC {
            return Ok(());
        }
        let start = c.at;
        let opcode = c.fixed::<1>("a record's opcode")?[0];
        let len = c.u64("a record's length")?;
        let base = c.base + c.at;
        let mut body = Cursor {
            bytes: c.take(
                len,
                &format!("record 0x{opcode:02x} at byte {}", c.base + start),
            )?,
            at: 0,
            base,
        };
        match opcode {
            // Channel: id, schema id, topic, message encoding, metadata.
            0x04 => {
                let id = body.u16("a channel's id")?;
                body.u16("a channel's schema id")?;
                let topic = body.string("a channel's topic")?;
                body.string("a channel's message encoding")?;
                body.map("a channel's metadata")?;
                channels.insert(id, topic);
            }
            // Message: channel id, sequence, log time, publish time, then its data.
            0x05 => {
                let channel = body.u16("a message's channel")?;
                body.take(20, "a message's header")?;
                let Some(topic) = channels.get(&channel) else {
                    return Err(body.error(format!(
                        "a message on channel {channel}, which no channel record defines"
                    )));
                };
                let data = &body.bytes[body.at..];
                visit(Item::Message { topic, data }).map_err(|why| body.error(why))?;
            }
            // Chunk: start and end time, uncompressed size and CRC, compression, records.
            0x06 if top_level => {
                body.take(16, "a chunk's times")?;
                let size = body.u64("a chunk's uncompressed size")?;
                body.u32("a chunk's CRC")?;
                let compression = body.string("a chunk's compression")?;
                let records_len = body.u64("a chunk's records")?;
                let at = body.base + body.at;
                let compressed = body.take(records_len, "a chunk's records")?;
                if size > MAX_CHUNK_BYTES {
                    return Err(body.error(format!(
                        "a chunk claims {size} bytes uncompressed; recordings hold at most \
                         {MAX_CHUNK_BYTES} per chunk"
                    )));
                }
                let plain = match compression.as_str() {
                    "" => compressed.to_vec(),
                    "zstd" => {
                        let mut out = Vec::new();
                        zstd::stream::read::Decoder::new(compressed)
                            .and_then(|d| d.take(size + 1).read_to_end(&mut out))
                            .map_err(|e| {
                                body.error(format!("a zstd chunk does not decompress: {e}"))
                            })?;
                        out
                    }
                    other => {
                        return Err(body.error(format!(
                            "chunk compression {other:?} is not supported (zstd or none)"
                        )))
                    }
                };
                if plain.len() as u64 != size {
                    return Err(body.error(format!(
                        "a chunk decompresses to {} bytes, its record says {size}",
                        plain.len()
                    )));
                }
                let mut inner = Cursor {
                    bytes: &plain,
                    at: 0,
                    base: at,
                };
                records(&mut inner, false, channels, visit)?;
            }
            0x06 => return Err(body.error("a chunk inside a chunk".into())),
            // Metadata: name, then a string map.
            0x0c => {
                let name = body.string("a metadata record's name")?;
                let values = body.map("a metadata record's values")?;
                visit(Item::Metadata { name, values }).map_err(|why| body.error(why))?;
            }
            // Data end, footer: nothing the replay needs follows.
            0x0f | 0x02 if top_level => return Ok(()),
            // Header, schemas, indexes, statistics, attachments: nothing the replay needs.
            _ => {}
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
        let mut out = vec![opcode];
        out.extend_from_slice(&(body.len() as u64).to_le_bytes());
        out.extend_from_slice(body);
        out
    }

    fn visit_all(bytes: &[u8]) -> Result<usize, FormatError> {
        let mut n = 0;
        read(bytes, &mut |_| {
            n += 1;
            Ok(())
        })?;
        Ok(n)
    }

    #[test]
    fn lengths_past_the_data_are_errors_not_allocations() {
        let mut file = MAGIC.to_vec();
        // A metadata record whose name claims 4 GiB.
        let mut body = u32::MAX.to_le_bytes().to_vec();
        body.extend_from_slice(b"abc");
        file.extend(record(0x0c, &body));
        let e = visit_all(&file).unwrap_err();
        assert!(e.why.contains("claims 4294967295 bytes"), "{e}");
        // A record claiming 2^40 bytes.
        let mut file = MAGIC.to_vec();
        file.push(0x0c);
        file.extend_from_slice(&(1u64 << 40).to_le_bytes());
        assert!(visit_all(&file).unwrap_err().why.contains("1099511627776"));
        // A chunk claiming 2^40 bytes uncompressed.
        let mut chunk = vec![0u8; 16];
        chunk.extend_from_slice(&(1u64 << 40).to_le_bytes());
        chunk.extend_from_slice(&[0; 4]);
        chunk.extend_from_slice(&0u32.to_le_bytes());
        chunk.extend_from_slice(&0u64.to_le_bytes());
        let mut file = MAGIC.to_vec();
        file.extend(record(0x06, &chunk));
        assert!(visit_all(&file).unwrap_err().why.contains("at most"));
    }

    #[test]
    fn metadata_is_read_and_the_magic_is_required() {
        let mut body = 7u32.to_le_bytes().to_vec();
        body.extend_from_slice(b"episode");
        let mut map = Vec::new();
        for s in ["task", "close_box"] {
            map.extend_from_slice(&(s.len() as u32).to_le_bytes());
            map.extend_from_slice(s.as_bytes());
        }
        body.extend_from_slice(&(map.len() as u32).to_le_bytes());
        body.extend_from_slice(&map);
        let mut file = MAGIC.to_vec();
        file.extend(record(0x0c, &body));
        let mut seen = Vec::new();
        read(&file, &mut |item| {
            if let Item::Metadata { name, values } = item {
                seen.push((name, values));
            }
            Ok(())
        })
        .unwrap();
        assert_eq!(seen[0].0, "episode");
        assert_eq!(seen[0].1["task"], "close_box");
        assert!(visit_all(b"\x89MCAP1\r\n").is_err());
    }
}
