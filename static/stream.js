// A session's WebSocket stream (api/stream.md): connecting, subscribing,
// reconnecting after a dropped connection, binary frames decoded
// (frame_codec.js), JSON messages parsed, control messages sent with ids.
// It knows nothing of the page: what it hears goes to its handlers.

import { getSession, sessionPath, streamTicket, token } from "./api.js";
import { decodeFrame, FrameError } from "./frame_codec.js";

// The stream protocol this viewer speaks.
export const PROTOCOL = 1;

// Every frame, with every field.
const SUBSCRIPTION = { type: "subscribe", fields: ["positions", "strain_energy", "observables"] };

// The wait before reconnecting after the `retry`-th failure in a row, ms.
export const retryWait = (retry) => Math.min(5000, 300 * 2 ** retry);

export class Stream {
  // `on` holds the handlers, each optional:
  //   open()              connected (the subscription is sent)
  //   message(m)          each JSON message (after a hello of this protocol)
  //   frame(f)            each binary frame, decoded (frame_codec.js)
  //   badFrame(err)       a binary message that is not a frame this viewer knows
  //   protocol(hello)     a hello of another protocol: the stream stops
  //   close(ev)           the connection closed, however
  //   ended(ev)           closed with 1000 after the session ended: no reconnect
  //   gone(err)           the session does not exist (any more): no reconnect
  //   retry(wait, ev)     reconnecting in `wait` ms
  //   isEnded()           whether the session's last known status is final
  constructor(id, on = {}) {
    this.id = id;
    this.on = on;
    this.sock = null;
    this.retries = 0;
    this.stopped = false;
    this.timer = null;
    this.nextId = 1;
  }

  get isOpen() {
    return !!this.sock && this.sock.readyState === WebSocket.OPEN;
  }

  // Open the stream (with a token: through a fresh single-use ticket, as
  // a browser cannot set headers on the upgrade). Returns this.
  connect() {
    this.detach();
    this.opening = this.open();
    return this;
  }

  async open() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    let path = `${sessionPath(this.id)}/stream`;
    if (token()) {
      try {
        path = (await streamTicket(this.id)).stream;
      } catch (e) {
        if (e.code === "not_found") this.on.gone?.(e);
        else this.on.refused?.(e);
        return;
      }
      if (this.stopped) return;
    }
    const sock = new WebSocket(`${proto}//${location.host}${path}`);
    sock.binaryType = "arraybuffer";
    this.sock = sock;
    const live = () => sock === this.sock && !this.stopped;
    sock.onopen = () => {
      if (!live()) return;
      this.retries = 0;
      sock.send(JSON.stringify(SUBSCRIPTION));
      this.on.open?.();
    };
    sock.onmessage = (ev) => {
      if (!live()) return;
      if (typeof ev.data === "string") this.text(JSON.parse(ev.data));
      else this.binary(ev.data);
    };
    sock.onclose = async (ev) => {
      if (sock !== this.sock) return;
      this.on.close?.(ev);
      if (this.stopped) return;
      if (ev.code === 1000 && this.on.isEnded?.()) {
        this.on.ended?.(ev);
        return;
      }
      // Tell a gone session from a dropped connection.
      try {
        await getSession(this.id);
      } catch (e) {
        if (e.code === "not_found") {
          this.on.gone?.(e);
          return;
        }
      }
      if (!live()) return;
      const wait = retryWait(this.retries++);
      this.on.retry?.(wait, ev);
      this.timer = setTimeout(() => live() && this.connect(), wait);
    };
    return this;
  }

  text(m) {
    if (m.type === "hello" && m.protocol !== PROTOCOL) {
      this.stopped = true;
      this.on.protocol?.(m);
      this.sock.close();
      return;
    }
    this.on.message?.(m);
  }

  binary(buf) {
    let f;
    try {
      f = decodeFrame(buf);
    } catch (e) {
      if (!(e instanceof FrameError)) throw e;
      this.on.badFrame?.(e);
      return;
    }
    this.on.frame?.(f);
  }

  // Send a JSON message; false when not connected.
  send(msg) {
    if (!this.isOpen) return false;
    this.sock.send(JSON.stringify(msg));
    return true;
  }

  // Send a control operation ({op, ...}); its id (answered by an `ack` or
  // `error` with that id), or null when not connected.
  control(control) {
    if (!this.isOpen) return null;
    const id = this.nextId++;
    this.send({ type: "control", id, control });
    return id;
  }

  // Close the connection as a network failure would: the stream reconnects.
  drop(code = 4000, reason = "dropped") {
    if (this.sock) this.sock.close(code, reason);
  }

  // Close for good: no reconnect, no more handler calls.
  close() {
    this.stopped = true;
    this.detach();
  }

  detach() {
    clearTimeout(this.timer);
    const old = this.sock;
    this.sock = null;
    if (old) {
      old.onopen = old.onmessage = old.onclose = null;
      old.close();
    }
  }
}
