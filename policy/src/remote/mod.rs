//! Policies behind a socket, over openpi's websocket + msgpack-numpy protocol
//! (`../shared/reference/mind-policy.md` §4.1): [`codec`] for the encoding, [`client`] for the
//! harness as a client of a policy server.

pub mod client;
pub mod codec;
