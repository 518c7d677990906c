//! Close codes of the session stream (RFC 6455 section 7.4) and the close
//! frame that answers each way a client can break the protocol.

use axum::extract::ws::{CloseFrame, Utf8Bytes};
use tungstenite::error::{CapacityError, Error as WsError};

/// The session has ended or was deleted.
pub const NORMAL: u16 = 1000;
/// The server is shutting down.
pub const GOING_AWAY: u16 = 1001;
/// The client broke the framing rules (unmasked frame, reserved bits or
/// opcodes, a stray continuation, a fragmented or oversized control frame,
/// a close code that may not be sent).
pub const PROTOCOL_ERROR: u16 = 1002;
/// A text message that is not UTF-8.
pub const INVALID_DATA: u16 = 1007;
/// The client did not keep up: a message not taken, or a ping not
/// answered, within the send timeout.
pub const POLICY: u16 = 1008;
/// A client message over the size limit.
pub const TOO_BIG: u16 = 1009;

/// A close frame's reason is at most 123 bytes (125 of payload less the
/// code).
const MAX_REASON_BYTES: usize = 123;

/// A close frame with `code` and `reason`, cut at a character boundary to
/// fit a control frame.
pub fn frame(code: u16, reason: impl Into<String>) -> CloseFrame {
    let mut reason = reason.into();
    if reason.len() > MAX_REASON_BYTES {
        let mut end = MAX_REASON_BYTES;
        while !reason.is_char_boundary(end) {
            end -= 1;
        }
        reason.truncate(end);
    }
    CloseFrame {
        code,
        reason: Utf8Bytes::from(reason),
    }
}

/// The close frame that answers a read error of the WebSocket layer, or
/// `None` where the connection is already gone (a reset, an I/O error, a
/// closed connection) and nothing can be sent. `limit` is the message size
/// limit the client is told of.
pub fn for_read_error(error: axum::Error, limit: usize) -> Option<CloseFrame> {
    let inner = error.into_inner();
    let Ok(error) = inner.downcast::<WsError>() else {
        return None;
    };
    match *error {
        WsError::Utf8(_) => Some(frame(INVALID_DATA, "text message is not valid UTF-8")),
        WsError::Capacity(CapacityError::MessageTooLong { size, .. }) => Some(frame(
            TOO_BIG,
            format!("message of {size} bytes or more is over the limit of {limit}"),
        )),
        WsError::Capacity(e) => Some(frame(TOO_BIG, e.to_string())),
        WsError::Protocol(tungstenite::error::ProtocolError::ResetWithoutClosingHandshake) => None,
        WsError::Protocol(e) => Some(frame(PROTOCOL_ERROR, format!("protocol error: {e}"))),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_reason_is_cut_at_a_character_boundary() {
        let f = frame(PROTOCOL_ERROR, "é".repeat(100));
        assert!(f.reason.len() <= MAX_REASON_BYTES);
        assert_eq!(f.reason.len(), 122);
        assert!(f.reason.as_str().chars().all(|c| c == 'é'));
    }

    #[test]
    fn read_errors_map_to_their_codes() {
        let code = |e: WsError| for_read_error(axum::Error::new(e), 10).map(|f| f.code);
        assert_eq!(code(WsError::Utf8("bad".into())), Some(INVALID_DATA));
        assert_eq!(
            code(WsError::Capacity(CapacityError::MessageTooLong {
                size: 50,
                max_size: 40
            })),
            Some(TOO_BIG)
        );
        assert_eq!(
            code(WsError::Protocol(
                tungstenite::error::ProtocolError::NonZeroReservedBits
            )),
            Some(PROTOCOL_ERROR)
        );
        assert_eq!(code(WsError::ConnectionClosed), None);
        assert_eq!(
            code(WsError::Io(std::io::ErrorKind::BrokenPipe.into())),
            None
        );
    }
}
