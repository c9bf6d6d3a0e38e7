// The gateway's public API as the player uses it (contract: team brief, "Public API contract").
// URLs are relative to the page, so the player also works when the gateway sits under a prefix.

/** An API error in the envelope's terms, plus the HTTP status and Retry-After when known. */
export class ApiError extends Error {
  constructor({ type = "error", message = "Unknown error", field = null }, status = null, retryAfterS = null) {
    super(message);
    this.type = type;
    this.field = field;
    this.status = status;
    this.retryAfterS = retryAfterS;
  }

  toJSON() {
    return { type: this.type, message: this.message, field: this.field, status: this.status,
      retryAfterS: this.retryAfterS };
  }
}

/** The ApiError a failed fetch Response carries (envelope if present, else the status text). */
export async function errorFromResponse(response) {
  const retry = response.headers.get("Retry-After");
  const retryAfterS = retry !== null && retry !== "" && !Number.isNaN(Number(retry)) ? Number(retry) : null;
  let body = null;
  try {
    body = await response.json();
  } catch {
    body = null;
  }
  if (body && body.error && typeof body.error === "object") {
    return new ApiError(body.error, response.status, retryAfterS);
  }
  if (body && body.detail) {
    // FastAPI's default shape, in case a route bypasses the envelope.
    const detail = Array.isArray(body.detail) ? body.detail[0] : { msg: String(body.detail) };
    // The API's one field-path format (proto/v1/errors.py): dots between names, [i] for indices.
    const parts = Array.isArray(detail.loc) ? detail.loc : [];
    const loc = parts.slice(["body", "query", "path"].includes(parts[0]) ? 1 : 0);
    const field = loc.map((p, i) => (typeof p === "number" ? `[${p}]` : i ? `.${p}` : p)).join("") || null;
    return new ApiError({ type: "validation_error", message: detail.msg || String(body.detail), field },
      response.status, retryAfterS);
  }
  const type = response.status === 429 ? "rate_limited" : response.status === 503 ? "stage_unavailable" : "http_error";
  return new ApiError({ type, message: `${response.status} ${response.statusText}`.trim() },
    response.status, retryAfterS);
}

// The API key, when the gateway requires one: a header on HTTP, `?api_key=` on the WebSocket
// (browsers cannot set headers on a WebSocket).
let apiKey = "";

export function setApiKey(key) {
  apiKey = (key || "").trim();
}

function authHeaders(headers = {}) {
  return apiKey ? { ...headers, Authorization: `Bearer ${apiKey}` } : headers;
}

export async function getJSON(url) {
  let response;
  try {
    response = await fetch(url, { headers: authHeaders({ Accept: "application/json" }) });
  } catch (exc) {
    throw new ApiError({ type: "network_error", message: `Cannot reach the gateway (${exc.message}).` });
  }
  if (!response.ok) throw await errorFromResponse(response);
  return response.json();
}

/** GET a binary resource (e.g. v1/character.glb) with the API key; resolves to an ArrayBuffer. */
export async function getBytes(url) {
  let response;
  try {
    response = await fetch(url, { headers: authHeaders() });
  } catch (exc) {
    throw new ApiError({ type: "network_error", message: `Cannot reach the gateway (${exc.message}).` });
  }
  if (!response.ok) throw await errorFromResponse(response);
  return response.arrayBuffer();
}

/** POST /v1/generate with the given format; resolves to a Blob of the whole body. */
export async function generateFile(request, format) {
  let response;
  try {
    response = await fetch("v1/generate", {
      method: "POST",
      headers: authHeaders({ "Content-Type": "application/json" }),
      body: JSON.stringify({ ...request, format }),
    });
  } catch (exc) {
    throw new ApiError({ type: "network_error", message: `Cannot reach the gateway (${exc.message}).` });
  }
  if (!response.ok) throw await errorFromResponse(response);
  const blob = await response.blob();
  if (format === "json") {
    // A stream that failed after its start carries the error inside the body.
    try {
      const body = JSON.parse(await blob.text());
      if (body && body.error && !body.frames) throw new ApiError(body.error, response.status);
    } catch (exc) {
      if (exc instanceof ApiError) throw exc;
    }
  }
  return blob;
}

/** Decode a binary frame chunk (proto/v1/frames.py, magic "SMF1") into wire-style frames. */
export function decodeFrameChunk(buffer) {
  const bytes = new Uint8Array(buffer);
  const magic = String.fromCharCode(...bytes.subarray(0, 4));
  if (magic !== "SMF1") throw new Error("binary message is not a frame chunk");
  const headerLen = new DataView(buffer).getUint32(4, true);
  const header = JSON.parse(new TextDecoder().decode(bytes.subarray(8, 8 + headerLen)));
  const { start_frame: start, nframes, njoints, fps, segment_ids: segs } = header;
  const width = 3 + 4 * njoints;
  const body = new Float32Array(buffer.slice(8 + headerLen, 8 + headerLen + nframes * width * 4));
  const frames = [];
  for (let i = 0; i < nframes; i++) {
    const row = body.subarray(i * width, (i + 1) * width);
    const rotations = [];
    for (let j = 0; j < njoints; j++) rotations.push(Array.from(row.subarray(3 + 4 * j, 7 + 4 * j)));
    frames.push({ frame: start + i, t: (start + i) / fps, root: Array.from(row.subarray(0, 3)),
      rotations, segment: segs[i] });
  }
  return frames;
}

/**
 * Open WebSocket /v1/stream, send the GenerateRequest, and dispatch what comes back:
 * handlers.onPlan(msg), onPick(pick, msg), onFrames(frames, msg), onDone(msg), onError(ApiError), and
 * onCast(msg) for a story with several characters (then every message has its `character`).
 * Returns {close()}; closing stops the generation on the server.
 */
export function streamGenerate(request, handlers) {
  const url = new URL("v1/stream", window.location.href);
  url.protocol = url.protocol === "https:" ? "wss:" : "ws:";
  if (apiKey) url.searchParams.set("api_key", apiKey);
  const ws = new WebSocket(url);
  ws.binaryType = "arraybuffer";
  let finished = false;
  let closedByUs = false;
  let castLeft = 1; // done messages still to come
  const fail = (err) => {
    if (finished) return;
    finished = true;
    handlers.onError(err);
  };
  ws.onopen = () => ws.send(JSON.stringify(request));
  ws.onmessage = (event) => {
    if (finished) return;
    let msg;
    try {
      if (event.data instanceof ArrayBuffer) {
        handlers.onFrames(decodeFrameChunk(event.data));
        return;
      }
      msg = JSON.parse(event.data);
    } catch (exc) {
      fail(new ApiError({ type: "protocol_error", message: `Bad message from the gateway: ${exc.message}` }));
      return;
    }
    switch (msg.type) {
      // a story with several characters: a cast message first, then each character's messages
      // (each with its `character`), the stream finished at the last character's done
      // (a stream whose frames come as they are final sends a second, final cast message before the dones)
      case "cast": castLeft = msg.characters.length; if (handlers.onCast) handlers.onCast(msg); break;
      case "plan": handlers.onPlan(msg); break;
      case "pick": handlers.onPick(msg.pick, msg); break;
      case "frames": handlers.onFrames(msg.frames, msg); break;
      case "done": castLeft -= 1; finished = castLeft <= 0; handlers.onDone(msg); break;
      case "error": {
        const e = msg.error || {};
        fail(new ApiError(e, e.status ?? null, e.retry_after_s ?? null));
        break;
      }
      default: break; // unknown kinds are ignored: v1 may add message kinds
    }
  };
  ws.onerror = () => {};
  ws.onclose = (event) => {
    if (finished || closedByUs) return;
    const reason = event.reason ? `: ${event.reason}` : "";
    const type = event.code === 1013 ? "stage_unavailable" : event.code === 1008 ? "rejected" : "connection_closed";
    fail(new ApiError({ type, message: `The stream closed before it finished (code ${event.code}${reason}).` }));
  };
  return {
    close() {
      closedByUs = true;
      finished = true;
      if (ws.readyState <= 1) ws.close(1000, "client stopped");
    },
  };
}

/** Which control an error belongs next to: "apikey", "story", "scene" or "generate". */
export function errorTarget(err) {
  const field = String(err.field || "");
  if (/^authorization$/i.test(field) || /unauthorized|forbidden/.test(err.type || "") || err.status === 401) {
    return "apikey";
  }
  if (/^(body\.)?story\b/.test(field) || /location/.test(err.type || "")) return "story";
  if (/^(body\.)?scene/.test(field)) return "scene";
  return "generate";
}

/** A sentence for a person: what went wrong and, where it helps, what to do. */
export function describeError(err) {
  const status = err.status;
  const type = err.type || "";
  const saysWhen = /try again|retry/i.test(err.message || "");
  const retry = err.retryAfterS != null && !saysWhen ? ` Try again in ${err.retryAfterS} s.` : "";
  if (status === 429 || /rate|too_many/.test(type)) {
    return `Too many requests: ${err.message}${retry || (saysWhen ? "" : " Try again shortly.")}`;
  }
  if (status === 503 || /unavailable|stage_down/.test(type)) {
    return `A pipeline stage is unavailable: ${err.message}${retry}`;
  }
  return err.message;
}
