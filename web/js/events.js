// The session's Server-Sent Events stream (GET /api/v1/sessions/{id}/events), read with
// fetch so the bearer token can travel in a header (EventSource cannot send one).
// Reconnects with back-off. It does not resume with Last-Event-ID: glintd numbers its
// events from 1 again after a restart, so an old id would hide every new event. Instead
// the console re-reads the session once the stream is live again (onState 'live' after
// 'reconnecting'), which covers whatever happened while it was down.

export class EventStream {
  // onEvent(type, data, id); onState('connecting' | 'live' | 'reconnecting' | 'closed', detail)
  constructor(api, sessionId, { onEvent, onState }) {
    this.api = api;
    this.sessionId = sessionId;
    this.onEvent = onEvent;
    this.onState = onState;
    this.lastId = null;
    this.stopped = false;
    this.retryMs = 1000;
    this.controller = null;
    this.run();
  }

  close() {
    this.stopped = true;
    if (this.controller) this.controller.abort();
    this.onState('closed', '');
  }

  async run() {
    let attempt = 0;
    while (!this.stopped) {
      this.onState(attempt === 0 ? 'connecting' : 'reconnecting', attempt ? `attempt ${attempt}` : '');
      this.controller = new AbortController();
      try {
        const headers = this.api.headers({ Accept: 'text/event-stream' });
        const res = await fetch(`${this.api.base}/sessions/${this.sessionId}/events`,
          { headers, signal: this.controller.signal, cache: 'no-store' });
        // 404: the daemon does not know the session (deleted, or a daemon that is stopping
        // or still starting): keep asking, slowly; a deletion arrives as session_deleted.
        if (res.status === 404) throw new Error('the daemon does not know this session (now)');
        if (!res.ok || !res.body) throw new Error(`HTTP ${res.status}`);
        this.onState('live', '');
        attempt = 0;
        await this.read(res.body);
        if (this.stopped) return;
        throw new Error('the stream ended');
      } catch (e) {
        if (this.stopped) return;
        attempt += 1;
        this.onState('reconnecting', e.message);
        const wait = Math.min(10000, this.retryMs * Math.min(attempt, 5));
        await new Promise((r) => setTimeout(r, wait));
      }
    }
  }

  async read(body) {
    const reader = body.pipeThrough(new TextDecoderStream()).getReader();
    let buffer = '';
    for (;;) {
      const { value, done } = await reader.read();
      if (done) return;
      buffer += value;
      let cut;
      while ((cut = buffer.search(/\r?\n\r?\n/)) >= 0) {
        const block = buffer.slice(0, cut);
        buffer = buffer.slice(cut).replace(/^\r?\n\r?\n/, '');
        this.dispatch(block);
      }
    }
  }

  dispatch(block) {
    let type = 'message', id = null;
    const data = [];
    for (const line of block.split(/\r?\n/)) {
      if (!line || line.startsWith(':')) continue;
      const colon = line.indexOf(':');
      const field = colon < 0 ? line : line.slice(0, colon);
      const value = colon < 0 ? '' : line.slice(colon + 1).replace(/^ /, '');
      if (field === 'event') type = value;
      else if (field === 'data') data.push(value);
      else if (field === 'id') id = value;
      else if (field === 'retry' && /^\d+$/.test(value)) this.retryMs = Number(value);
    }
    if (id !== null) this.lastId = id;
    if (!data.length) return;
    let parsed;
    try {
      parsed = JSON.parse(data.join('\n'));
    } catch (_) {
      parsed = data.join('\n');
    }
    this.onEvent(type, parsed, id);
  }
}
