// @ts-check
// Unit tests of the access logic (js/auth.js) and the websocket send budget (js/socket.js).

import { test } from "node:test";
import assert from "node:assert/strict";

import {
  AuthState, DEFAULT_NAME, NAME_KEY, NAME_MAX, TOKEN_KEY, authHeaders, cleanName, commandBlock,
  controlTransition, describeHolder, errorFor, isLeaseConflict, isLoginLockout, normalizeControl,
  takeTokenFromUrl, tokenFromInput, withToken, wsUrlFor,
} from "../js/auth.js";
import { MAX_MSGS_PER_S, SendBudget } from "../js/socket.js";
import { SEND_HZ } from "../js/pilot_input.js";

/** @param {Record<string, string>} [init] */
function mem(init = {}) {
  const m = new Map(Object.entries(init));
  return {
    getItem: (/** @type {string} */ k) => (m.has(k) ? /** @type {string} */ (m.get(k)) : null),
    setItem: (/** @type {string} */ k, /** @type {unknown} */ v) => m.set(k, String(v)),
    removeItem: (/** @type {string} */ k) => m.delete(k),
    m,
  };
}
/** @typedef {import("../js/auth.js").Block} Block */
/** @typedef {import("../js/auth.js").AuthEvent} AuthEvent */

const BOB = { client_id: "ws-b0b", name: "bob", via: "websocket", since: 1700000000 };

test("takeTokenFromUrl: removes only the token, keeps other params and the hash", () => {
  assert.deepEqual(takeTokenFromUrl("http://h:8000/?token=abc123"), { token: "abc123", url: "http://h:8000/" });
  const r = takeTokenFromUrl("http://h:8000/index.html?x=1&token=t%2Bk&y=2#charts");
  assert.equal(r.token, "t+k");
  assert.equal(r.url, "http://h:8000/index.html?x=1&y=2#charts");
  const none = takeTokenFromUrl("http://h:8000/dives.html?x=1");
  assert.equal(none.token, null);
  assert.equal(none.url, "http://h:8000/dives.html?x=1");
  assert.equal(takeTokenFromUrl("http://h/?token=").token, null);
});

test("tokenFromInput: a bare token or a pasted login URL", () => {
  assert.equal(tokenFromInput("  pilot-token-123 \n"), "pilot-token-123");
  assert.equal(tokenFromInput("http://192.168.2.1:8000/?token=abc_DEF-9"), "abc_DEF-9");
  assert.equal(tokenFromInput("/?token=xyz"), "xyz");
  assert.equal(tokenFromInput(""), null);
  assert.equal(tokenFromInput("   "), null);
  assert.equal(tokenFromInput("http://h:8000/"), "http://h:8000/"); // no token in it: sent as is, refused
});

test("cleanName: printable, one line, bounded, default", () => {
  assert.equal(cleanName("  alice  "), "alice");
  assert.equal(cleanName("a\nb\tc\u0007"), "a b c");
  assert.equal(DEFAULT_NAME, ""); // no name of its own: the station's default for its role
  assert.equal(cleanName(""), "");
  assert.equal(cleanName(" \t "), "");
  assert.equal(cleanName(null), "");
  assert.equal(cleanName("x".repeat(100)).length, NAME_MAX);
  const emoji = cleanName("🐙".repeat(40)); // counted in code points, none cut in half
  assert.equal(Array.from(emoji).length, NAME_MAX);
  assert.equal(emoji, "🐙".repeat(NAME_MAX));
});

test("authHeaders: bearer token, client id once known", () => {
  assert.deepEqual(authHeaders(null, null), {});
  assert.deepEqual(authHeaders("tok", null), { Authorization: "Bearer tok" });
  assert.deepEqual(authHeaders("tok", "ws-1"), { Authorization: "Bearer tok", "X-GCS-Client": "ws-1" });
  assert.deepEqual(authHeaders("tok", "ws-1", "alice"), { Authorization: "Bearer tok", "X-GCS-Client": "ws-1", "X-GCS-Name": "alice" });
  // a header must be ISO-8859-1 for fetch(): other names are left to the websocket URL
  assert.deepEqual(authHeaders("tok", null, "Zoë 🐙"), { Authorization: "Bearer tok" });
});

test("wsUrlFor: token and name in the query, wss on https", () => {
  assert.equal(wsUrlFor({ protocol: "http:", host: "h:8000" }, "a b", "Alice Pilot"), "ws://h:8000/api/v1/ws?token=a+b&name=Alice+Pilot");
  // no name: none sent, and the station names the dashboard by its role
  assert.equal(wsUrlFor({ protocol: "https:", host: "h" }, "t", ""), "wss://h/api/v1/ws?token=t");
  assert.equal(wsUrlFor({ protocol: "https:", host: "h" }, "t", "  "), "wss://h/api/v1/ws?token=t");
  const u = new URL(wsUrlFor({ protocol: "http:", host: "h" }, "t&x=1", "n"));
  assert.equal(u.searchParams.get("token"), "t&x=1");
});

test("withToken: download links carry the token", () => {
  assert.equal(withToken("/api/v1/recordings/d1/mcap", "t/k"), "/api/v1/recordings/d1/mcap?token=t%2Fk");
  assert.equal(withToken("/api/v1/recordings/d1/csv?x=1", "t"), "/api/v1/recordings/d1/csv?x=1&token=t");
  assert.equal(withToken("/a#b", "t"), "/a?token=t#b");
  assert.equal(withToken("/a", null), "/a");
  assert.equal(withToken(null, "t"), null);
});

test("describeHolder and normalizeControl", () => {
  assert.match(describeHolder(BOB), /^bob \(websocket\) since \d\d:\d\d:\d\d$/);
  assert.equal(describeHolder(null), "nobody");
  assert.deepEqual(normalizeControl({ holder: BOB, you_hold: false }, "ws-me").you_hold, false);
  // status.control has no you_hold: derived from the client id
  assert.equal(normalizeControl({ holder: { ...BOB, client_id: "ws-me" } }, "ws-me").you_hold, true);
  assert.equal(normalizeControl({ holder: BOB }, "ws-me").you_hold, false);
  assert.equal(normalizeControl({ holder: null, you_hold: true }, "ws-me").you_hold, false);
  assert.deepEqual(normalizeControl(null, "x"), { holder: null, you_hold: false });
});

test("commandBlock: observer always, pilot only when another holds the lease", () => {
  assert.equal(commandBlock({ role: null, control: { holder: BOB, you_hold: false } }), null);
  assert.equal(commandBlock({ role: "pilot", control: { holder: null, you_hold: false } }), null);
  assert.equal(commandBlock({ role: "pilot", control: { holder: BOB, you_hold: true } }), null);
  const c = /** @type {Block} */ (commandBlock({ role: "pilot", control: { holder: BOB, you_hold: false } }));
  assert.equal(c.kind, "control");
  assert.match(c.reason, /another pilot holds control/);
  assert.match(c.reason, /bob/);
  const o = /** @type {Block} */ (commandBlock({ role: "observer", control: { holder: null, you_hold: false } }));
  assert.equal(o.kind, "observer");
  assert.match(o.reason, /[Oo]bserver/);
});

test("controlTransition", () => {
  const mine = { holder: { ...BOB, client_id: "ws-me" }, you_hold: true };
  const theirs = { holder: BOB, you_hold: false };
  const nobody = { holder: null, you_hold: false };
  assert.equal(controlTransition(mine, theirs), "lost");
  assert.equal(controlTransition(mine, nobody), "released");
  assert.equal(controlTransition(theirs, mine), "gained");
  assert.equal(controlTransition(theirs, nobody), null);
  assert.equal(controlTransition(mine, mine), null);
});

test("errorFor, isLeaseConflict, isLoginLockout", () => {
  const m = { type: "error", detail: [{ field: "control", value: null, msg: "control is held by bob" }] };
  assert.equal(errorFor(m, "control"), "control is held by bob");
  assert.equal(errorFor(m, "rate"), null);
  assert.equal(errorFor({ type: "telemetry" }, "control"), null);
  assert.ok(isLeaseConflict(409, "control is held by bob (websocket) since 12:00:00; POST /api/v1/control/take to take over"));
  assert.ok(!isLeaseConflict(409, "disturbances exist only on the simulator"));
  assert.ok(!isLeaseConflict(422, "control is held by"));
  assert.ok(isLoginLockout(429, "too many wrong tokens from 1.2.3.4; retry in 40 s"));
  assert.ok(!isLoginLockout(429, null));
});

test("AuthState: token from the URL into session storage, name from local storage", () => {
  const session = mem();
  const local = mem({ [NAME_KEY]: "alice" });
  const a = new AuthState({ session, local });
  assert.equal(a.name, "alice");
  assert.ok(a.loginNeeded);
  const clean = a.adoptFromUrl("http://h:8000/?token=pilot-token-123");
  assert.equal(clean, "http://h:8000/");
  assert.equal(session.getItem(TOKEN_KEY), "pilot-token-123");
  assert.ok(!a.loginNeeded);
  assert.deepEqual(a.headers(), { Authorization: "Bearer pilot-token-123", "X-GCS-Name": "alice" });
  // a reload of the same tab keeps the token
  assert.equal(new AuthState({ session, local }).token, "pilot-token-123");
  a.setName("  Bob  ");
  assert.equal(local.getItem(NAME_KEY), "Bob");
  assert.equal(a.wsUrl({ protocol: "http:", host: "h" }), "ws://h/api/v1/ws?token=pilot-token-123&name=Bob");
  // a chosen name is kept over the station's default
  a.onHello({ type: "hello", client_id: "ws-1", role: "pilot", name: "Bob" });
  assert.equal(a.name, "Bob");
});

test("AuthState: the station's default name is shown, never kept as a choice", () => {
  const local = mem();
  const a = new AuthState({ session: mem({ [TOKEN_KEY]: "t" }), local });
  a.onHello({ type: "hello", client_id: "ws-9", role: "observer", name: "observer-0b1c@10.0.0.8" });
  assert.equal(a.name, "observer-0b1c@10.0.0.8");
  // the session form applied with the name as shown: still no choice of its own
  a.setName("observer-0b1c@10.0.0.8");
  assert.equal(local.getItem(NAME_KEY), null);
  assert.equal(a.wsUrl({ protocol: "http:", host: "h" }), "ws://h/api/v1/ws?token=t");
  a.setName("Carol");
  assert.equal(local.getItem(NAME_KEY), "Carol");
  a.setName(""); // cleared: back to the station's default at the next connection
  assert.equal(local.getItem(NAME_KEY), "");
  assert.equal(a.wsUrl({ protocol: "http:", host: "h" }), "ws://h/api/v1/ws?token=t");
});

test("AuthState: hello, control moves, disconnect, login", () => {
  const a = new AuthState({ session: mem({ [TOKEN_KEY]: "t" }), local: mem() });
  /** @type {AuthEvent[]} */
  const events = [];
  a.on((e) => events.push(e));
  assert.equal(a.name, ""); // none chosen: no name until the station gives one
  assert.deepEqual(a.headers(), { Authorization: "Bearer t" });
  a.onHello({ type: "hello", client_id: "ws-me", client_secret: "s3cret-of-me", role: "pilot", name: "pilot-3f2a@10.0.0.7", control: { holder: { client_id: "ws-me", name: "pilot-3f2a@10.0.0.7", via: "websocket", since: 1 }, you_hold: true } });
  assert.equal(a.clientId, "ws-me");
  assert.equal(a.role, "pilot");
  assert.equal(a.name, "pilot-3f2a@10.0.0.7"); // the station's default, as the others see it
  assert.ok(a.canCommand());
  // REST acts as this dashboard with the secret only its websocket was told, never the public id
  assert.deepEqual(a.headers(), { Authorization: "Bearer t", "X-GCS-Client": "s3cret-of-me", "X-GCS-Name": "pilot-3f2a@10.0.0.7" });
  // a reconnection asks for a default again (a new token may be an observer's), not this one
  assert.equal(a.wsUrl({ protocol: "http:", host: "h" }), "ws://h/api/v1/ws?token=t");
  events.length = 0;
  a.onControl({ type: "control", holder: BOB, you_hold: false });
  const moved = /** @type {Extract<AuthEvent, {type: "control"}>} */ (events.find((e) => e.type === "control"));
  assert.equal(moved.transition, "lost");
  assert.equal(/** @type {Block} */ (a.block()).kind, "control");
  // the same state again tells nobody
  events.length = 0;
  a.onControl({ type: "control", holder: BOB, you_hold: false });
  assert.equal(events.length, 0);
  // status.control carries a you_hold computed for nobody: ours comes from the client id
  a.onControl({ holder: { ...BOB, client_id: "ws-me" }, you_hold: false }, "status");
  assert.equal(a.control.you_hold, true);
  a.onControl({ holder: BOB, you_hold: false }, "websocket");
  a.onDisconnect();
  assert.equal(a.clientId, null);
  assert.deepEqual(a.headers(), { Authorization: "Bearer t", "X-GCS-Name": "pilot-3f2a@10.0.0.7" });
  a.requireLogin("wrong token");
  assert.ok(a.loginNeeded);
  assert.equal(events.at(-2)?.type, "login");
  a.setToken("t2");
  assert.ok(!a.loginNeeded);
  assert.equal(a.role, null); // a new token: role unknown until the next hello
});

test("AuthState.fetch sends nothing while a token is needed", async () => {
  const a = new AuthState({ session: mem(), local: mem() });
  let called = 0;
  const orig = globalThis.fetch;
  globalThis.fetch = async () => { called += 1; return new Response("{}", { status: 200 }); };
  try {
    await assert.rejects(a.fetch("/api/v1/status"), (/** @type {{status?: number}} */ e) => e.status === 401);
    assert.equal(called, 0);
    a.setToken("tok");
    let seen = null;
    globalThis.fetch = async (url, init) => { seen = /** @type {RequestInit} */ (init).headers; return new Response(JSON.stringify({ detail: "wrong token" }), { status: 401 }); };
    const res = await a.fetch("/api/v1/status", { headers: { "Content-Type": "application/json" } });
    assert.equal(res.status, 401);
    assert.deepEqual(seen, { Authorization: "Bearer tok", "Content-Type": "application/json" });
    assert.ok(a.loginNeeded);
    assert.equal(a.loginReason, "wrong token");
  } finally {
    globalThis.fetch = orig;
  }
});

test("SendBudget: never more than max messages in any second", () => {
  const b = new SendBudget(MAX_MSGS_PER_S, 1000);
  let sent = 0;
  const times = [];
  // try to send every 10 ms for 5 s (100 Hz): the budget lets MAX per second through
  for (let t = 0; t < 5000; t += 10) if (b.take(t)) { sent += 1; times.push(t); }
  for (let i = MAX_MSGS_PER_S; i < times.length; i++) assert.ok(times[i] - times[i - MAX_MSGS_PER_S] >= 1000);
  assert.ok(sent <= 5 * MAX_MSGS_PER_S);
  assert.ok(b.waitMs(4999) >= 0);
  // 20 Hz input plus a rate request every 250 ms fit under the budget without a drop
  const c = new SendBudget();
  const events = [];
  for (let t = 0; t < 10000; t += 1000 / SEND_HZ) events.push(t);
  for (let t = 5; t < 10000; t += 250) events.push(t);
  events.sort((x, y) => x - y);
  let dropped = 0;
  for (const t of events) if (!c.take(t)) dropped += 1;
  assert.ok(SEND_HZ + 4 <= MAX_MSGS_PER_S);
  assert.equal(dropped, 0);
  assert.ok(MAX_MSGS_PER_S <= 25);
});

test("a command waits for the websocket's hello, then goes out as this dashboard's", async () => {
  const a = new AuthState({ session: mem({ [TOKEN_KEY]: "t" }), local: mem() });
  const waiting = a.whenIdentified(1000);
  assert.equal(a.clientId, null);
  a.onHello({ type: "hello", client_id: "ws-late", client_secret: "secret-late", role: "pilot", control: { holder: null, you_hold: false } });
  assert.equal(await waiting, true);
  assert.equal(a.headers()["X-GCS-Client"], "secret-late");
  assert.equal(await a.whenIdentified(1000), true); // known: at once
});

test("without a hello in time a command still goes, as a script's would", async () => {
  const a = new AuthState({ session: mem({ [TOKEN_KEY]: "t" }), local: mem() });
  assert.equal(await a.whenIdentified(20), false);
  assert.equal(a.headers()["X-GCS-Client"], undefined);
});
