// One Track session over marrt-server's WebSocket endpoint (/v1/track): each binary message is one
// serialized marrt.v1.TrackRequest (page -> server) or TrackResponse (server -> page), exactly the
// gRPC stream's messages. The session ends with a text message holding the final status as JSON
// ({"code": "OK" | "INVALID_ARGUMENT" | ..., "message": "..."}) and a close code (1000, or 4000 + the
// gRPC code). Browsers cannot set headers: a token travels as a subprotocol, access_token.<token>,
// offered beside marrt.v1 (so it stays out of URLs and access logs), and a named session's id as
// the query parameter `session`, which balancers hash on as they do on gRPC's x-marrt-session
// header (the server holds it to the open's session id).

// The proto, parsed in the page by protobufjs (vendor/protobuf.min.js, from npm); the server ships
// the same file it was built from.
export async function loadProtocol(url = 'proto/marrt/v1/marrt.proto') {
  const root = await protobuf.load(url);
  return {
    root,
    request: root.lookupType('marrt.v1.TrackRequest'),
    response: root.lookupType('marrt.v1.TrackResponse'),
  };
}

// The session's messages as plain objects: enums as their names, 64-bit integers as numbers.
const kToObject = { enums: String, longs: Number, bytes: Uint8Array, defaults: false, oneofs: true };

export class TrackSocket {
  // protocol: loadProtocol()'s result. handlers: onResponse(object), onEnd({code, message, closeCode}).
  constructor(protocol, { token = '', session = '', handlers }) {
    this.protocol = protocol;
    this.handlers = handlers;
    const scheme = location.protocol === 'https:' ? 'wss:' : 'ws:';
    const query = session ? `?session=${encodeURIComponent(session)}` : '';
    this.url = `${scheme}//${location.host}/v1/track${query}`;
    this.protocols = token ? ['marrt.v1', `access_token.${token}`] : ['marrt.v1'];
    this.finalStatus = null;
    this.ws = null;
  }

  // Connects and sends `open` (a SessionOpen as a plain object); resolves once the socket is open.
  start(open) {
    return new Promise((resolve, reject) => {
      const ws = new WebSocket(this.url, this.protocols);
      ws.binaryType = 'arraybuffer';
      this.ws = ws;
      ws.onopen = () => { this.send({ open }); resolve(); };
      ws.onerror = () => reject(new Error(`cannot reach ${this.url}`));
      ws.onmessage = (event) => this.receive(event.data);
      ws.onclose = (event) => {
        clearTimeout(this.closeTimer);
        const status = this.finalStatus ?? { code: 'UNAVAILABLE', message: event.reason || 'the connection closed' };
        this.handlers.onEnd({ ...status, closeCode: event.code });
      };
    });
  }

  get isOpen() { return this.ws !== null && this.ws.readyState === WebSocket.OPEN; }

  // Bytes not yet handed to the network: the page sends a frame only when this is small.
  get buffered() { return this.ws ? this.ws.bufferedAmount : 0; }

  send(request) {
    const { request: type } = this.protocol;  // fromObject takes enum names and throws on a wrong type
    this.ws.send(type.encode(type.fromObject(request)).finish());
  }

  sendFrame(jpeg, clientSequence, timestampS) {
    this.send({ frame: { timestampS, clientSequence, encoded: { encoding: 'IMAGE_ENCODING_JPEG', data: jpeg } } });
  }

  placeAnchor(anchorId, u, v) { this.send({ control: { placeAnchor: { anchorId, u, v } } }); }

  reset() { this.send({ control: { reset: {} } }); }

  // Ends the session: the server answers the pending frames, then sends the final status; a server
  // that does not close within 5 s (a network gone) is left.
  close() {
    if (this.isOpen) {
      this.send({ control: { close: {} } });
      this.closeTimer = setTimeout(() => this.abort(), 5000);
    } else {
      this.ws?.close();
    }
  }

  // Closes the socket at once (no answer from the server).
  abort() { this.ws?.close(4000, 'no answer'); }

  receive(data) {
    if (typeof data === 'string') {  // the final status, just before the close frame
      try { this.finalStatus = JSON.parse(data); } catch { this.finalStatus = { code: 'UNKNOWN', message: data }; }
      return;
    }
    const { response: type } = this.protocol;
    const message = type.toObject(type.decode(new Uint8Array(data)), kToObject);
    this.handlers.onResponse(message);
  }
}
