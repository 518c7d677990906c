// Frames received and not yet drawn.
//
// The server's clock and the display's both tick at about 60 Hz but not in
// step: frames arrive with jitter, two in one display interval and none in
// the next. Drawing only the newest at each display frame would skip one of
// the two and redraw nothing in the gap; instead each display frame takes
// the oldest waiting frame, so every frame is shown. More than MAX_WAITING
// waiting (the drawing cannot keep up) and the oldest are dropped, which
// bounds the added latency to MAX_WAITING frames.
export const MAX_WAITING = 2;

export class FrameQueue {
  constructor() {
    this.items = [];
  }

  push(frame) {
    this.items.push(frame);
    if (this.items.length > MAX_WAITING) this.items.splice(0, this.items.length - MAX_WAITING);
  }

  // How many frames wait.
  get size() {
    return this.items.length;
  }

  // The oldest waiting frame, or null.
  next() {
    return this.items.length ? this.items.shift() : null;
  }

  clear() {
    this.items.length = 0;
  }
}
