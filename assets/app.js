// lumberjack controller display. Plain JS, no dependencies.
'use strict';

(() => {
  const SVGNS = 'http://www.w3.org/2000/svg';
  const COLORS = ['#4fc3f7', '#ffb74d', '#aed581', '#f48fb1', '#fff176', '#ce93d8', '#80cbc4', '#ffab91', '#e0e0e0', '#90caf9'];
  const DEFAULT_SEPARATION_NM = 5;
  const DEFAULT_VSEP_FT = 1000;
  const DEFAULT_DEADLINE_S = 20;
  // Locked aircraft (`manoeuvrable: false`) are drawn grey: they keep their trajectory.
  const LOCKED_COLOR = '#8d99a6';

  const $ = (sel) => document.querySelector(sel);

  const ui = {
    status: $('#status'),
    example: $('#example'),
    request: $('#request'),
    requestHint: $('#request-hint'),
    file: $('#file'),
    resolve: $('#resolve'),
    cancel: $('#cancel'),
    error: $('#error'),
    map: $('#map'),
    mapWrap: $('#map-wrap'),
    time: $('#time'),
    timeLabel: $('#time-label'),
    play: $('#play'),
    gotoCpa: $('#goto-cpa'),
    legendHalfSep: $('#legend-halfsep'),
    deadline: $('#deadline-progress'),
    deadlineLabel: $('#deadline-label'),
    discretisation: $('#discretisation'),
    summary: $('#summary'),
    fuelChart: $('#fuel-chart'),
    profile: $('#profile'),
    profileWrap: $('#profile-wrap'),
    losses: $('#losses'),
    warnings: $('#warnings'),
    orders: $('#orders'),
    choice: $('#choice'),
    summaryTitle: $('#summary-title'),
    probeOrders: $('#probe-orders'),
    probeComplete: $('#probe-complete'),
    probeLoad: $('#probe-load'),
    probe: $('#probe'),
    probeResult: $('#probe-result'),
    probeCallsign: $('#probe-callsign'),
    probeT: $('#probe-t'),
    probeKind: $('#probe-kind'),
    probeValue: $('#probe-value'),
    probeAdd: $('#probe-add'),
    probeHint: $('#probe-hint'),
  };

  const st = {
    req: null,          // parsed conflict request
    world: null,        // derived geometry of the request (see buildWorld)
    advisory: null,     // the plan shown: the latest advisory, or the picked alternative
    latest: null,       // the latest (least-fuel) advisory
    alternatives: new Map(), // label -> latest `alternative` event of that label
    picked: 'least-fuel', // the label of the plan shown ('probe': a probe's picture)
    probed: null,       // the probe's picture or completion shown when picked is 'probe'
    probeEdited: false, // the trial orders were edited since they were filled from the plan
    tracks: null,       // tracks of the best advisory (or nominal ones), by callsign
    cpa: null,          // closest pair at closest approach
    fuel: [],           // [{t_ms, kg}]
    progress: null,
    done: null,
    count: 0,
    bounds: null,       // world bounds, only grows during a run
    running: false,
    controller: null,
    conflictUrl: null,
    startedAt: 0,
    timer: null,
    playTimer: null,
    view: null,         // world -> pixel transform of the last render
    profileView: null,  // time/altitude -> pixel transform of the profile strip
  };

  // ------------------------------------------------------------------ utils

  function el(tag, attrs, ...children) {
    const e = document.createElement(tag);
    setAttrs(e, attrs);
    for (const c of children) if (c != null) e.append(c);
    return e;
  }
  function sv(tag, attrs, ...children) {
    const e = document.createElementNS(SVGNS, tag);
    setAttrs(e, attrs);
    for (const c of children) if (c != null) e.append(c);
    return e;
  }
  function setAttrs(e, attrs) {
    if (!attrs) return;
    for (const [k, v] of Object.entries(attrs)) if (v != null && v !== false) e.setAttribute(k, String(v));
  }
  const arr = (v) => (Array.isArray(v) ? v : []);
  const isNum = (v) => typeof v === 'number' && Number.isFinite(v);
  const fmt = (v, d = 1) => (isNum(v) ? v.toFixed(d) : '—');
  const plural = (n, one, many) => `${n} ${n === 1 ? one : many}`;

  function fmtT(t) {
    if (!isNum(t)) return 'T+--:--';
    const s = Math.max(0, Math.round(t));
    const mm = Math.floor(s / 60);
    const ss = s % 60;
    return `T+${String(mm).padStart(2, '0')}:${String(ss).padStart(2, '0')}`;
  }

  function niceStep(raw) {
    if (!(raw > 0)) return 1;
    const p = Math.pow(10, Math.floor(Math.log10(raw)));
    const m = raw / p;
    const n = m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10;
    return n * p;
  }
  function niceFloor(raw) { // largest 1/2/5 * 10^k <= raw
    if (!(raw > 0)) return 1;
    const p = Math.pow(10, Math.floor(Math.log10(raw)));
    const m = raw / p;
    return (m >= 5 ? 5 : m >= 2 ? 2 : 1) * p;
  }

  function setStatus(state, text) {
    ui.status.dataset.state = state;
    delete ui.status.dataset.bestEffort;
    ui.status.textContent = text;
  }

  // ------------------------------------------------------------- geometry

  function allRequestPositions(req) {
    const out = [];
    for (const a of arr(req.aircraft)) {
      if (a && a.position) out.push(a.position);
      for (const p of arr(a && a.route)) out.push(p);
      if (a && a.exit) out.push(a.exit);
    }
    for (const z of arr(req.forbidden_zones)) for (const p of arr(z && z.polygon)) out.push(p);
    return out.filter((p) => p && typeof p === 'object');
  }

  // Plane positions are used as is. For lat/lon requests we project everything
  // (request and trajectory points) with one local equirectangular projection, so
  // the picture is self-consistent whatever projection the server uses.
  function makeProjection(req) {
    const pts = allRequestPositions(req);
    const geo = pts.some((p) => isNum(p.lat_deg) && isNum(p.lon_deg));
    if (!geo) {
      return { geo: false, fn: (p) => (p && isNum(p.x_nm) && isNum(p.y_nm) ? { x: p.x_nm, y: p.y_nm } : null) };
    }
    const g = pts.filter((p) => isNum(p.lat_deg) && isNum(p.lon_deg));
    const lat0 = g.reduce((s, p) => s + p.lat_deg, 0) / g.length;
    const lon0 = g.reduce((s, p) => s + p.lon_deg, 0) / g.length;
    const k = Math.cos((lat0 * Math.PI) / 180);
    return {
      geo: true,
      fn: (p) => {
        if (!p) return null;
        if (isNum(p.lat_deg) && isNum(p.lon_deg)) return { x: (p.lon_deg - lon0) * 60 * k, y: (p.lat_deg - lat0) * 60 };
        if (isNum(p.x_nm) && isNum(p.y_nm)) return { x: p.x_nm, y: p.y_nm };
        return null;
      },
    };
  }

  // The request's wind as layers sorted by base: one object is one layer from the ground
  // up; a list is layers each applying from its base up (a single one may omit its base).
  // Like the service, the lowest layer also applies below its base.
  function windLayers(req) {
    const list = Array.isArray(req.wind) ? req.wind : req.wind && typeof req.wind === 'object' ? [req.wind] : [];
    return list
      .filter((l) => l && isNum(l.from_deg) && isNum(l.speed_kt))
      .map((l) => ({ base: isNum(l.base_ft) ? l.base_ft : null, from: l.from_deg, kt: l.speed_kt }))
      .sort((u, w) => (u.base ?? -Infinity) - (w.base ?? -Infinity));
  }

  // The air mass's motion at alt_ft, kt (east, north): it blows FROM `from`.
  function windAt(layers, altFt) {
    if (!layers.length) return { x: 0, y: 0 };
    let l = layers[0];
    for (const c of layers) if (c.base == null || !isNum(altFt) || c.base <= altFt) l = c;
    const r = (l.from * Math.PI) / 180;
    return { x: -Math.sin(r) * l.kt, y: -Math.cos(r) * l.kt };
  }

  // Ground speed along a course at true airspeed tas in wind w (the wind triangle).
  function groundSpeedAlong(courseDeg, tas, w) {
    const r = (courseDeg * Math.PI) / 180;
    const along = w.x * Math.sin(r) + w.y * Math.cos(r);
    const cross = w.x * Math.cos(r) - w.y * Math.sin(r);
    const gs = Math.sqrt(Math.max(tas * tas - cross * cross, 0)) + along;
    return gs > 1 ? gs : tas;
  }

  // Standard rates the service uses for a cleared level given with no rate (ft/min).
  const STD_CLIMB_FPM = 1500;
  const STD_DESCENT_FPM = 2000;
  const LEVEL_FPM = 300;

  // The nominal altitude profile: on at the reported rate to the cleared level, then level.
  function nominalProfile(a, tEnd) {
    const alt0 = isNum(a.altitude_ft) ? a.altitude_ft : null;
    if (alt0 == null) return [];
    const cleared = isNum(a.cleared_level_ft) ? a.cleared_level_ft : null;
    let rate = isNum(a.vertical_rate_fpm) && Math.abs(a.vertical_rate_fpm) >= LEVEL_FPM ? a.vertical_rate_fpm : 0;
    if (!rate && cleared != null && cleared !== alt0) rate = cleared > alt0 ? STD_CLIMB_FPM : -STD_DESCENT_FPM;
    if (!rate || cleared == null || (cleared - alt0) * rate <= 0) return [{ t: 0, alt: alt0 }, { t: tEnd, alt: alt0 }];
    const tLevel = ((cleared - alt0) / rate) * 60;
    if (tLevel >= tEnd) return [{ t: 0, alt: alt0 }, { t: tEnd, alt: alt0 + (rate * tEnd) / 60 }];
    return [{ t: 0, alt: alt0 }, { t: tLevel, alt: cleared }, { t: tEnd, alt: cleared }];
  }

  function buildWorld(req) {
    const proj = makeProjection(req);
    const wind = windLayers(req);
    const color = new Map();
    const aircraft = [];
    arr(req.aircraft).forEach((a, i) => {
      if (!a || typeof a !== 'object') return;
      const cs = typeof a.callsign === 'string' ? a.callsign : `#${i}`;
      const locked = a.manoeuvrable === false;
      color.set(cs, locked ? LOCKED_COLOR : COLORS[i % COLORS.length]);
      const start = proj.fn(a.position);
      const exit = proj.fn(a.exit);
      const route = arr(a.route)
        .map((p, k) => ({ name: p && typeof p.name === 'string' ? p.name : `WP${k + 1}`, named: !!(p && p.name), pt: proj.fn(p) }))
        .filter((r) => r.pt);
      const exitName = a.exit && typeof a.exit.name === 'string' ? a.exit.name : 'EXIT';
      const alt = isNum(a.altitude_ft) ? a.altitude_ft : null;
      const gs = isNum(a.ground_speed_kt) && a.ground_speed_kt > 0 ? a.ground_speed_kt : null;
      const tas = isNum(a.speed_kt) && a.speed_kt > 0 ? a.speed_kt : null;
      const w = windAt(wind, alt);
      const nominal = nominalPath(start, [...route.map((r) => r.pt), exit].filter(Boolean), tas, gs, w, a.exit_speed_kt);
      const tEnd = nominal.length ? nominal[nominal.length - 1].t : 0;
      aircraft.push({
        cs, type: a.type, alt, start, exit, exitName, route, locked, nominal,
        profile: nominalProfile(a, Math.max(tEnd, 60)),
        track: isNum(a.track_deg) ? a.track_deg : null,
        gs: gs ?? (tas ?? 400),
        rate: isNum(a.vertical_rate_fpm) ? a.vertical_rate_fpm : 0,
        cleared: isNum(a.cleared_level_ft) ? a.cleared_level_ft : null,
        color: color.get(cs),
      });
    });
    const zones = arr(req.forbidden_zones)
      .filter((z) => z && Array.isArray(z.polygon))
      .map((z) => ({ name: z.name || '', pts: z.polygon.map(proj.fn).filter(Boolean) }));
    return {
      proj,
      wind,
      aircraft,
      zones,
      color,
      sep: isNum(req.separation_nm) && req.separation_nm > 0 ? req.separation_nm : DEFAULT_SEPARATION_NM,
      vsep: isNum(req.vertical_separation_ft) ? req.vertical_separation_ft : DEFAULT_VSEP_FT,
      deadline: isNum(req.deadline_s) && req.deadline_s > 0 ? req.deadline_s : DEFAULT_DEADLINE_S,
    };
  }

  // The do-nothing path over the ground through the route points to the exit, a display
  // aid (the service's own nominal may hold a heading first): ground speed as reported, or
  // the true airspeed through the wind along each leg; the exit speed is reached at the exit.
  function nominalPath(start, points, tas, gs, w, exitSpeed) {
    if (!start || !points.length) return [];
    const out = [];
    let t = 0;
    let prev = start;
    const speedOn = (hdg) => gs ?? groundSpeedAlong(hdg, tas ?? 400, w);
    let hdg = headingOf(points[0].x - start.x, points[0].y - start.y, 0);
    out.push({ t: 0, x: start.x, y: start.y, v: speedOn(hdg), hdg });
    points.forEach((p, k) => {
      const d = Math.hypot(p.x - prev.x, p.y - prev.y);
      hdg = headingOf(p.x - prev.x, p.y - prev.y, hdg);
      const v0 = speedOn(hdg);
      const last = k === points.length - 1;
      const v1 = last && isNum(exitSpeed) && exitSpeed > 0 && gs == null ? groundSpeedAlong(hdg, exitSpeed, w) : v0;
      out[out.length - 1].v = v0;
      out[out.length - 1].hdg = hdg;
      t += ((2 * d) / (v0 + v1)) * 3600;
      out.push({ t, x: p.x, y: p.y, v: v1, hdg });
      prev = p;
    });
    return out;
  }

  function headingOf(dx, dy, fallback) {
    if (Math.hypot(dx, dy) < 1e-9) return fallback;
    const h = (Math.atan2(dx, dy) * 180) / Math.PI;
    return (h + 360) % 360;
  }

  // A trajectory of the advisory: breakpoints with their true airspeed and air heading
  // (`air`: the wind is added between them, the API's motion rule) and altitude.
  function trackFromAdvisory(a, proj, fallbackAlt) {
    const tr = [];
    for (const p of arr(a.trajectory)) {
      const q = proj.geo && isNum(p.lat_deg) && isNum(p.lon_deg) ? proj.fn(p) : { x: p.x_nm, y: p.y_nm };
      if (!q || !isNum(q.x) || !isNum(q.y) || !isNum(p.t_s)) continue;
      tr.push({
        t: p.t_s, x: q.x, y: q.y,
        v: isNum(p.speed_kt) ? p.speed_kt : 0,
        hdg: isNum(p.heading_deg) ? p.heading_deg : 0,
        alt: isNum(p.alt_ft) ? p.alt_ft : fallbackAlt,
        air: isNum(p.heading_deg) && isNum(p.speed_kt),
      });
    }
    tr.sort((u, w) => u.t - w.t);
    return tr;
  }

  function profileOf(tr) {
    return tr.filter((p) => isNum(p.alt)).map((p) => ({ t: p.t, alt: p.alt }));
  }

  // The climb/descend orders of an advisory's aircraft (issue 13), by time: the profile
  // strip marks them, the order list gives their level and rate.
  const isLevelOrder = (o) => !!o && (o.kind === 'climb' || o.kind === 'descend') && isNum(o.t_s) && isNum(o.level_ft);
  const levelOrders = (adv) => arr(adv && adv.orders).filter(isLevelOrder).sort((u, w) => u.t_s - w.t_s);

  // How a profile leaves its first altitude: 'climb' or 'descent' the first way it moves
  // by a foot or more (a descent and the climb back to the level is a 'descent'), else 'level'.
  function verticalOf(prof) {
    if (!prof.length) return 'level';
    const alt0 = prof[0].alt;
    const moved = prof.find((p) => Math.abs(p.alt - alt0) >= 1);
    if (!moved) return 'level';
    return moved.alt > alt0 ? 'climb' : 'descent';
  }

  // Altitude at time t: linear between profile points, level beyond them.
  function altAt(prof, t) {
    if (!prof || !prof.length) return null;
    if (t <= prof[0].t) return prof[0].alt;
    const last = prof[prof.length - 1];
    if (t >= last.t) return last.alt;
    let k = 1;
    while (prof[k].t < t) k++;
    const a = prof[k - 1];
    const b = prof[k];
    return b.t > a.t ? a.alt + ((b.alt - a.alt) * (t - a.t)) / (b.t - a.t) : b.alt;
  }

  // Position at time t. Between two breakpoints of an advisory, the API's motion rule: the
  // first's heading held, the airspeed linear in time, the wind at the segment's mid-point
  // altitude added; what remains of the difference to the second point (the display's own
  // projection of lat/lon) is spread linearly so the path passes through both. Nominal
  // paths are over the ground: a straight line at constant acceleration.
  function posAt(tr, t) {
    if (!tr || tr.length === 0) return null;
    const first = tr[0];
    const last = tr[tr.length - 1];
    if (t <= first.t) return { x: first.x, y: first.y, v: first.v, hdg: first.hdg, before: t < first.t };
    if (t >= last.t) return { x: last.x, y: last.y, v: last.v, hdg: last.hdg, after: t > last.t };
    let lo = 0;
    let hi = tr.length - 1;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (tr[mid].t <= t) lo = mid; else hi = mid;
    }
    const a = tr[lo];
    const b = tr[hi];
    const T = b.t - a.t;
    const tau = t - a.t;
    const v = T > 0 ? a.v + ((b.v - a.v) * tau) / T : b.v;
    const hdg = headingOf(b.x - a.x, b.y - a.y, a.hdg);
    if (!(T > 0)) return { x: b.x, y: b.y, v, hdg };
    const acc = (b.v - a.v) / T;
    const airNm = (dt) => (a.v * dt + 0.5 * acc * dt * dt) / 3600;
    if (a.air) {
      const w = windAt(st.world ? st.world.wind : [], isNum(a.alt) && isNum(b.alt) ? (a.alt + b.alt) / 2 : a.alt);
      const r = (a.hdg * Math.PI) / 180;
      const rule = (dt) => ({ x: Math.sin(r) * airNm(dt) + (w.x * dt) / 3600, y: Math.cos(r) * airNm(dt) + (w.y * dt) / 3600 });
      const end = rule(T);
      const now = rule(tau);
      const f = tau / T;
      const gs = Math.hypot(Math.sin(r) * v + w.x, Math.cos(r) * v + w.y);
      return { x: a.x + now.x + (b.x - a.x - end.x) * f, y: a.y + now.y + (b.y - a.y - end.y) * f, v, gs, hdg };
    }
    const total = airNm(T);
    const f = total > 1e-9 ? Math.min(1, Math.max(0, airNm(tau) / total)) : tau / T;
    return { x: a.x + f * (b.x - a.x), y: a.y + f * (b.y - a.y), v, hdg };
  }

  // Closest pair of aircraft and its time of closest approach, in 3-D: the smallest
  // horizontal distance while the pair is vertically closer than the minimum (altitudes
  // from the profiles), sampled every second over the time both are flying, then refined
  // (the refinement also closes in on the moment a level change takes one of them out of,
  // or into, the other's band of levels). When no pair is ever vertically that close, the
  // horizontally closest pair, flagged.
  function closestApproach(list, vsep) {
    const close3d = closestOf(list, vsep, true);
    if (close3d) return close3d;
    const flat = closestOf(list, vsep, false);
    return flat && { ...flat, vertSep: true };
  }

  function closestOf(list, vsep, vertical) {
    let best = null;
    for (let i = 0; i < list.length; i++) {
      for (let j = i + 1; j < list.length; j++) {
        const c = closestPair(list[i], list[j], vsep, vertical);
        if (c && (!best || c.d < best.d)) best = { ...c, i, j, a: list[i], b: list[j] };
      }
    }
    return best;
  }

  function closestPair(A, B, vsep, vertical) {
    if (!A.tr.length || !B.tr.length) return null;
    const t0 = Math.max(A.tr[0].t, B.tr[0].t);
    const t1 = Math.max(t0, Math.min(A.tr[A.tr.length - 1].t, B.tr[B.tr.length - 1].t));
    const near = (t) => {
      if (!vertical) return true;
      const ha = altAt(A.prof, t);
      const hb = altAt(B.prof, t);
      return !isNum(ha) || !isNum(hb) || Math.abs(ha - hb) < vsep;
    };
    const dist = (t) => {
      const p = posAt(A.tr, t);
      const q = posAt(B.tr, t);
      return near(t) ? Math.hypot(p.x - q.x, p.y - q.y) : Infinity;
    };
    let bt = t0;
    let bd = Infinity;
    for (let t = t0; ; t += 1) {
      const tt = Math.min(t, t1);
      const d = dist(tt);
      if (d < bd) { bd = d; bt = tt; }
      if (tt >= t1) break;
    }
    if (!isFinite(bd)) return null;
    // ternary refinement around the best sample
    let lo = Math.max(t0, bt - 1);
    let hi = Math.min(t1, bt + 1);
    for (let k = 0; k < 30 && hi - lo > 1e-3; k++) {
      const m1 = lo + (hi - lo) / 3;
      const m2 = hi - (hi - lo) / 3;
      if (dist(m1) < dist(m2)) hi = m2; else lo = m1;
    }
    const tr = (lo + hi) / 2;
    const dr = dist(tr);
    if (dr < bd) { bd = dr; bt = tr; }
    const dAlt = Math.abs(altAt(A.prof, bt) - altAt(B.prof, bt));
    return { t: bt, d: bd, dAlt: isNum(dAlt) ? dAlt : null, pa: posAt(A.tr, bt), pb: posAt(B.tr, bt) };
  }

  // ", 1000 ft apart" when the pair is not at the same level at its closest approach.
  const dAltText = (c) => (isNum(c.dAlt) && c.dAlt >= 50 ? `, ${Math.round(c.dAlt)} ft apart` : '');

  // ---------------------------------------------------------------- state

  function setRequest(req) {
    st.req = req;
    st.world = buildWorld(req);
    resetResults();
    fillProbeCallsigns();
    ui.legendHalfSep.textContent = String(+(st.world.sep / 2).toFixed(2));
    renderAll();
  }

  function resetResults() {
    st.advisory = null;
    st.latest = null;
    st.alternatives = new Map();
    st.picked = LEAST_FUEL;
    st.probed = null;
    st.probeEdited = false;
    st.fuel = [];
    st.progress = null;
    st.done = null;
    st.count = 0;
    st.bounds = null;
    st.conflictUrl = null;
    updateDeadline(0);
    computeTracks();
  }

  function computeTracks() {
    const w = st.world;
    if (!w) { st.tracks = null; st.cpa = null; return; }
    // `nom`: the requested (nominal) altitude profile, drawn dashed beside an advised level change.
    const list = w.aircraft.map((a) => {
      let tr = a.nominal;
      let prof = a.profile;
      let levels = [];
      if (st.advisory) {
        const adv = (st.advisory.aircraft || []).find((x) => x.callsign === a.cs);
        if (adv) {
          tr = trackFromAdvisory(adv, w.proj, a.alt);
          prof = profileOf(tr);
          levels = levelOrders(adv);
        }
      }
      return { cs: a.cs, alt: a.alt, color: a.color, locked: a.locked, tr, prof, nom: a.profile, levels };
    });
    // aircraft that are in the advisory but not in the request (should not happen)
    if (st.advisory) {
      for (const adv of st.advisory.aircraft || []) {
        if (!w.color.has(adv.callsign)) {
          w.color.set(adv.callsign, COLORS[w.color.size % COLORS.length]);
          const tr = trackFromAdvisory(adv, w.proj, null);
          list.push({ cs: adv.callsign, alt: null, color: w.color.get(adv.callsign), locked: false, tr, prof: profileOf(tr), nom: [], levels: levelOrders(adv) });
        }
      }
    }
    st.tracks = list;
    st.cpa = list.length >= 2 ? closestApproach(list, w.vsep) : null;
    let tmax = 0;
    for (const a of list) if (a.tr.length) tmax = Math.max(tmax, a.tr[a.tr.length - 1].t);
    const max = Math.max(60, Math.ceil(tmax));
    ui.time.max = String(max);
    if (+ui.time.value > max) ui.time.value = String(max);
    ui.gotoCpa.disabled = !st.cpa;
  }

  // ------------------------------------------------------------------ map

  function growBounds() {
    const w = st.world;
    let b = st.bounds ? { ...st.bounds } : { x0: Infinity, y0: Infinity, x1: -Infinity, y1: -Infinity };
    const add = (p) => {
      if (!p) return;
      b.x0 = Math.min(b.x0, p.x); b.x1 = Math.max(b.x1, p.x);
      b.y0 = Math.min(b.y0, p.y); b.y1 = Math.max(b.y1, p.y);
    };
    for (const a of w.aircraft) { add(a.start); add(a.exit); a.route.forEach((r) => add(r.pt)); }
    for (const z of w.zones) z.pts.forEach(add);
    for (const a of st.tracks || []) a.tr.forEach(add);
    if (!isFinite(b.x0)) b = { x0: -10, y0: -10, x1: 10, y1: 10 };
    st.bounds = b;
    return b;
  }

  function renderMap() {
    renderProfile();
    ui.mapWrap.classList.toggle('best-effort', isBestEffort(st.advisory));
    const svg = ui.map;
    const W = Math.max(200, ui.mapWrap.clientWidth);
    const H = Math.max(200, ui.mapWrap.clientHeight);
    svg.setAttribute('viewBox', `0 0 ${W} ${H}`);
    svg.setAttribute('width', W);
    svg.setAttribute('height', H);
    svg.replaceChildren();
    const w = st.world;
    if (!w || !w.aircraft.length) {
      svg.append(sv('text', { x: W / 2, y: H / 2, class: 'map-hint', 'text-anchor': 'middle' },
        'Choose an example or paste a conflict request'));
      st.view = null;
      return;
    }
    const b = growBounds();
    const margin = 0.08;
    let dx = Math.max(b.x1 - b.x0, 10);
    let dy = Math.max(b.y1 - b.y0, 10);
    const cx = (b.x0 + b.x1) / 2;
    const cy = (b.y0 + b.y1) / 2;
    dx *= 1 + 2 * margin;
    dy *= 1 + 2 * margin;
    const pad = 24;
    const s = Math.min((W - 2 * pad) / dx, (H - 2 * pad) / dy);
    const X = (x) => W / 2 + (x - cx) * s;
    const Y = (y) => H / 2 - (y - cy) * s;
    st.view = { X, Y, s, W, H };
    const P = (p) => `${X(p.x).toFixed(1)},${Y(p.y).toFixed(1)}`;

    // grid
    const gx0 = cx - W / 2 / s;
    const gx1 = cx + W / 2 / s;
    const gy0 = cy - H / 2 / s;
    const gy1 = cy + H / 2 / s;
    const step = niceStep(Math.max(gx1 - gx0, gy1 - gy0) / 12);
    const grid = sv('g', { class: 'grid' });
    for (let x = Math.ceil(gx0 / step) * step; x <= gx1; x += step) {
      const xr = Math.round(x / step) * step;
      grid.append(sv('line', { x1: X(xr), y1: 0, x2: X(xr), y2: H, class: Math.abs(xr) < 1e-9 ? 'axis' : null }));
      grid.append(sv('text', { x: X(xr) + 3, y: H - 6, class: 'grid-label' }, String(+xr.toFixed(6))));
    }
    for (let y = Math.ceil(gy0 / step) * step; y <= gy1; y += step) {
      const yr = Math.round(y / step) * step;
      grid.append(sv('line', { x1: 0, y1: Y(yr), x2: W, y2: Y(yr), class: Math.abs(yr) < 1e-9 ? 'axis' : null }));
      grid.append(sv('text', { x: 4, y: Y(yr) - 3, class: 'grid-label' }, String(+yr.toFixed(6))));
    }
    svg.append(grid);

    // forbidden zones
    const zones = sv('g', { class: 'zones' });
    for (const z of w.zones) {
      if (z.pts.length < 2) continue;
      zones.append(sv('polygon', { class: 'zone', points: z.pts.map(P).join(' ') }, sv('title', null, `Forbidden zone ${z.name}`)));
      const c = z.pts.reduce((acc, p) => ({ x: acc.x + p.x / z.pts.length, y: acc.y + p.y / z.pts.length }), { x: 0, y: 0 });
      if (z.name) zones.append(sv('text', { x: X(c.x), y: Y(c.y), class: 'zone-label', 'text-anchor': 'middle', 'dominant-baseline': 'middle' }, z.name));
    }
    svg.append(zones);

    svg.append(staticLayer(w, X, Y, P));

    // best trajectories and order points
    const trajs = sv('g', { class: 'trajectories' });
    if (st.advisory) {
      for (const a of st.tracks) {
        if (a.tr.length < 1) continue;
        const d = a.tr.map((p, k) => `${k ? 'L' : 'M'}${P(p)}`).join(' ');
        const cls = `trajectory${a.locked ? ' locked' : ''}${isBestEffort(st.advisory) ? ' best-effort' : ''}`;
        trajs.append(sv('path', { class: cls, 'data-callsign': a.cs, d, stroke: a.color }));
        const adv = st.advisory.aircraft.find((x) => x.callsign === a.cs);
        for (const o of (adv && adv.orders) || []) {
          const p = posAt(a.tr, o.t_s);
          if (!p) continue;
          trajs.append(sv('circle', { class: 'order-mark', 'data-callsign': a.cs, cx: X(p.x), cy: Y(p.y), r: 4, stroke: a.color },
            sv('title', null, `${fmtT(o.t_s)} ${o.text}`)));
        }
      }
    }
    svg.append(trajs);

    // callsign labels near the start: level, and the cleared level when climbing or descending
    const labels = sv('g', { class: 'labels' });
    for (const a of w.aircraft) {
      if (!a.start) continue;
      const lx = X(a.start.x) + 8;
      const ly = Y(a.start.y) - 8;
      labels.append(sv('text', { class: `callsign${a.locked ? ' locked' : ''}`, 'data-callsign': a.cs, x: lx, y: ly, fill: a.color },
        a.cs + levelText(a) + (a.locked ? ' LOCKED' : '')));
    }
    svg.append(labels);

    // protected circles of the closest pair at closest approach
    const cpaG = sv('g', { class: 'cpa' });
    if (st.cpa) {
      const c = st.cpa;
      const lost = !c.vertSep && c.d < w.sep - 1e-6;
      const r = (w.sep / 2) * s;
      const cls = lost ? 'protected lost' : 'protected';
      cpaG.append(sv('line', { class: 'cpa-line', x1: X(c.pa.x), y1: Y(c.pa.y), x2: X(c.pb.x), y2: Y(c.pb.y) }));
      for (const [ac, p] of [[c.a, c.pa], [c.b, c.pb]]) {
        cpaG.append(sv('circle', { class: cls, 'data-callsign': ac.cs, cx: X(p.x), cy: Y(p.y), r },
          sv('title', null, `${ac.cs} at ${fmtT(c.t)}: protected radius ${w.sep / 2} NM`)));
      }
      const mx = (X(c.pa.x) + X(c.pb.x)) / 2;
      const my = Math.min(Y(c.pa.y), Y(c.pb.y)) - r - 6;
      cpaG.append(sv('text', { class: lost ? 'cpa-label lost' : 'cpa-label', x: mx, y: Math.max(14, my), 'text-anchor': 'middle' },
        `${c.a.cs}/${c.b.cs} ${c.d.toFixed(2)} NM at ${fmtT(c.t)}${dAltText(c)}${c.vertSep ? ' (vertically separated)' : lost ? ' — LOSS OF SEPARATION' : ''}`));
    }
    svg.append(cpaG);

    // positions at slider time
    svg.append(sv('g', { id: 'now-layer', class: 'now' }));
    renderNow();

    renderWind(svg, W);
    if (isBestEffort(st.advisory)) {
      svg.append(sv('text', { class: 'best-effort-banner', x: W / 2, y: 22, 'text-anchor': 'middle' },
        'BEST EFFORT — NOT SEPARATED'));
    }

    // scale bar and north arrow
    const lenNm = niceFloor(140 / s);
    const px = lenNm * s;
    const sx = 16;
    const sy = H - 26;
    const bar = sv('g', { class: 'scalebar' });
    bar.append(sv('rect', { x: sx - 6, y: sy - 18, width: px + 12, height: 28, class: 'scalebar-bg' }));
    bar.append(sv('path', { d: `M${sx},${sy - 5} V${sy} H${sx + px} V${sy - 5}` }));
    bar.append(sv('text', { x: sx + px / 2, y: sy - 7, 'text-anchor': 'middle' }, `${+lenNm.toFixed(6)} NM`));
    svg.append(bar);
    const north = sv('g', { class: 'north', transform: `translate(${W - 24},${30})` });
    north.append(sv('path', { d: 'M0,-14 L6,4 L0,0 L-6,4 Z' }));
    north.append(sv('text', { x: 0, y: 18, 'text-anchor': 'middle' }, 'N'));
    svg.append(north);
    svg.append(sv('text', { x: W - 44, y: 16, class: 'grid-label', 'text-anchor': 'end' },
      `grid ${+step.toFixed(6)} NM${w.proj.geo ? ' (local projection of lat/lon)' : ''}`));
  }

  // Nominal paths (through the route points), route points, start and exit markers, and
  // the reported ground track as a two-minute vector from the start.
  function staticLayer(w, X, Y, P) {
    const base = sv('g', { class: 'aircraft-static' });
    const directTargets = directWaypoints();
    for (const a of w.aircraft) {
      const lk = a.locked ? ' locked' : '';
      if (a.nominal.length >= 2) {
        const d = a.nominal.map((p, k) => `${k ? 'L' : 'M'}${P(p)}`).join(' ');
        base.append(sv('path', { class: `nominal${lk}`, 'data-callsign': a.cs, d, stroke: a.color }));
      }
      for (const r of a.route) {
        const g = sv('g', {
          class: `route-point${directTargets.has(`${a.cs}/${r.name}`) ? ' direct-target' : ''}`,
          'data-callsign': a.cs, 'data-name': r.name,
          transform: `translate(${X(r.pt.x).toFixed(1)},${Y(r.pt.y).toFixed(1)})`,
        });
        g.append(sv('path', { d: 'M0,-6 L5.5,4 L-5.5,4 Z', stroke: a.color }));
        g.append(sv('text', { x: 7, y: -5, class: 'fix-name' }, r.name));
        g.append(sv('title', null, `${a.cs} route point ${r.name}`));
        base.append(g);
      }
      if (a.exit) {
        base.append(sv('rect', { class: `exit${lk}${directTargets.has(`${a.cs}/${a.exitName}`) ? ' direct-target' : ''}`, 'data-callsign': a.cs, x: X(a.exit.x) - 5, y: Y(a.exit.y) - 5, width: 10, height: 10, stroke: a.color },
          sv('title', null, `${a.cs} exit ${a.exitName}`)));
        if (a.exitName !== 'EXIT') base.append(sv('text', { x: X(a.exit.x) + 8, y: Y(a.exit.y) + 4, class: 'fix-name' }, a.exitName));
      }
      if (a.start && isNum(a.track)) {
        const len = (a.gs * 120) / 3600;
        const r = (a.track * Math.PI) / 180;
        const end = { x: a.start.x + Math.sin(r) * len, y: a.start.y + Math.cos(r) * len };
        base.append(sv('line', { class: `track-vector${lk}`, 'data-callsign': a.cs, x1: X(a.start.x), y1: Y(a.start.y), x2: X(end.x), y2: Y(end.y), stroke: a.color },
          sv('title', null, `${a.cs} ground track ${Math.round(a.track)}°, 2 min`)));
      }
      if (a.start) {
        base.append(sv('circle', { class: `start${lk}`, 'data-callsign': a.cs, cx: X(a.start.x), cy: Y(a.start.y), r: 5, fill: a.color },
          sv('title', null, `${a.cs} start${a.locked ? ' (locked: keeps its trajectory)' : ''}`)));
      }
    }
    return base;
  }

  function renderNow() {
    const layer = ui.map.querySelector('#now-layer');
    const t = +ui.time.value;
    ui.timeLabel.textContent = fmtT(t);
    renderProfileNow(t);
    if (!layer || !st.view || !st.tracks) return;
    const { X, Y } = st.view;
    layer.replaceChildren();
    for (const a of st.tracks) {
      const p = posAt(a.tr, t);
      if (!p) continue;
      const g = sv('g', {
        class: `aircraft-now${p.after ? ' exited' : ''}${a.locked ? ' locked' : ''}`,
        'data-callsign': a.cs,
        transform: `translate(${X(p.x).toFixed(1)},${Y(p.y).toFixed(1)})`,
      });
      const alt = altAt(a.prof, t);
      const fl = isNum(alt) ? ` ${flText(alt)}` : '';
      g.append(sv('path', { d: 'M0,-9 L6,7 L0,3 L-6,7 Z', fill: a.color, transform: `rotate(${p.hdg.toFixed(1)})` }));
      // True airspeed; the ground speed beside it where the wind makes them differ.
      const gs = isNum(p.gs) && Math.abs(p.gs - p.v) >= 1 ? ` GS${Math.round(p.gs)}` : '';
      // A nominal path is over the ground: in wind its speed is the ground speed.
      const speed = a.tr[0] && !a.tr[0].air && st.world.wind.length ? `GS${Math.round(p.v)}` : `${Math.round(p.v)}kt${gs}`;
      g.append(sv('text', { x: 9, y: 14, class: 'now-label', fill: a.color }, `${a.cs} ${speed}${fl}`));
      g.append(sv('title', null, `${a.cs} ${fmtT(t)} track ${Math.round(p.hdg)} ${speed}${fl}`));
      layer.append(g);
    }
  }

  const flText = (alt) => `FL${String(Math.round(alt / 100)).padStart(3, '0')}`;

  // " FL350", or " FL330↑FL370" for an aircraft climbing (or descending) to a cleared level.
  function levelText(a) {
    if (!isNum(a.alt)) return '';
    const to = a.profile.length ? a.profile[a.profile.length - 1].alt : a.alt;
    if (Math.abs(to - a.alt) < 1) return ` ${flText(a.alt)}`;
    return ` ${flText(a.alt)}${to > a.alt ? '↑' : '↓'}${flText(to)}`;
  }

  // A best-effort advisory: the service found no separated solution (a conflict already
  // under way, or locked traffic in the way). Never to be shown as a separated one.
  const isBestEffort = (adv) => !!adv && (adv.separated === false || arr(adv.losses).length > 0);

  // "CS/NAME" of the route points that direct orders of the latest advisory go to.
  function directWaypoints() {
    const out = new Set();
    for (const ac of arr(st.advisory && st.advisory.aircraft)) {
      for (const o of arr(ac.orders)) if (o && typeof o.waypoint === 'string') out.add(`${ac.callsign}/${o.waypoint}`);
    }
    return out;
  }

  // The wind, top left of the map: one arrow per layer, pointing where the air goes.
  function renderWind(svg) {
    const w = st.world;
    if (!w || !w.wind.length) return;
    const layered = w.wind.length > 1;
    const g = sv('g', { class: 'wind', 'data-layers': w.wind.length });
    const rowH = 34;
    g.append(sv('rect', { class: 'wind-bg', x: 8, y: 8, width: 150, height: 20 + rowH * w.wind.length, rx: 3 }));
    g.append(sv('text', { class: 'wind-title', x: 16, y: 22 }, 'WIND'));
    // highest layer on top, as in a vertical section
    [...w.wind].reverse().forEach((l, k) => {
      const cy = 28 + rowH * k + rowH / 2;
      const row = sv('g', { class: 'wind-arrow', 'data-from': l.from, 'data-speed': l.kt, 'data-base': l.base ?? '' });
      const len = 10 + Math.min(14, l.kt / 10);
      row.append(sv('g', { transform: `translate(32,${cy}) rotate(${(l.from + 180) % 360})` },
        sv('line', { x1: 0, y1: len / 2, x2: 0, y2: -len / 2 }),
        sv('path', { d: `M0,${-len / 2 - 4} L4,${-len / 2 + 3} L-4,${-len / 2 + 3} Z` })));
      const from = String(Math.round(l.from) % 360).padStart(3, '0');
      const band = layered ? `${l.base == null || l.base <= 0 ? 'SFC' : flText(l.base)}+ ` : '';
      row.append(sv('text', { class: 'wind-label', x: 54, y: cy + 4 }, `${band}${from}°/${Math.round(l.kt)} kt`));
      row.append(sv('title', null, `wind from ${from}° at ${l.kt} kt${layered ? ` from ${l.base == null ? 'the surface' : `${l.base} ft`} up` : ''}`));
      g.append(row);
    });
    svg.append(g);
  }

  // ------------------------------------------------------- vertical profile

  // Altitude against time for each aircraft under the map: from the breakpoints' alt_ft
  // once there is an advisory, else the nominal climb or descent; the losses of a
  // best-effort advisory shaded; a cursor at the slider time. An aircraft the advisory
  // moves vertically also shows its requested profile dashed, and each climb/descend order
  // as a marker where it starts, labelled with its level, drawn dashed until the next one.
  function renderProfile() {
    const svg = ui.profile;
    const W = Math.max(200, ui.profileWrap.clientWidth);
    const H = 150;
    svg.setAttribute('viewBox', `0 0 ${W} ${H}`);
    svg.setAttribute('width', W);
    svg.setAttribute('height', H);
    svg.replaceChildren();
    st.profileView = null;
    const list = (st.tracks || []).filter((a) => a.prof && a.prof.length);
    if (!list.length) return;
    const v = profileScale(list, W, H);
    st.profileView = v;
    profileFrame(svg, v, W);
    const requested = sv('g', { class: 'profile-requested-layer' });
    const lines = sv('g', { class: 'profile-lines' });
    const marks = sv('g', { class: 'level-orders' });
    const labels = [];
    for (const a of list) {
      if (a.levels.length && a.nom.length) requested.append(profileRequested(a, v));
      lines.append(profileLine(a, v));
      a.levels.forEach((o, k) => marks.append(levelOrderMark(a, o, a.levels[k + 1], v)));
      const end = a.prof[a.prof.length - 1].alt;
      labels.push({ a, alt: end, y: v.Y(end) + 4 });
    }
    svg.append(requested, lines, marks);
    profileEndLabels(svg, labels, W - v.m.r + 4);
    svg.append(sv('g', { id: 'profile-now' }));
    renderProfileNow(+ui.time.value);
  }

  // The strip's time and altitude scales: every profile drawn, requested or advised, and
  // every level an order clears to, with a thousand feet to spare.
  function profileScale(list, W, H) {
    const m = { l: 52, r: 90, t: 10, b: 20 };
    const tMax = Math.max(60, +ui.time.max);
    let lo = Infinity;
    let hi = -Infinity;
    const add = (alt) => { lo = Math.min(lo, alt); hi = Math.max(hi, alt); };
    for (const a of list) {
      for (const p of a.prof) add(p.alt);
      if (a.levels.length) for (const p of a.nom) add(p.alt);
      for (const o of a.levels) add(o.level_ft);
    }
    lo = Math.floor((lo - 1000) / 1000) * 1000;
    hi = Math.ceil((hi + 1000) / 1000) * 1000;
    const X = (t) => m.l + (Math.min(t, tMax) / tMax) * (W - m.l - m.r);
    const Y = (alt) => H - m.b - ((alt - lo) / (hi - lo)) * (H - m.t - m.b);
    return { X, Y, H, m, tMax, lo, hi };
  }

  // Frame, loss bands of a best-effort advisory, flight-level grid and time labels.
  function profileFrame(svg, v, W) {
    const { X, Y, H, m, tMax, lo, hi } = v;
    svg.append(sv('rect', { class: 'chart-bg', x: m.l, y: m.t, width: W - m.l - m.r, height: H - m.t - m.b }));
    for (const loss of arr(st.advisory && st.advisory.losses)) {
      if (!isNum(loss.from_s) || !isNum(loss.to_s)) continue;
      svg.append(sv('rect', { class: 'loss-band', x: X(loss.from_s), y: m.t, width: Math.max(2, X(loss.to_s) - X(loss.from_s)), height: H - m.t - m.b },
        sv('title', null, `${arr(loss.pair).join('/')} not separated ${fmtT(loss.from_s)}–${fmtT(loss.to_s)}`)));
    }
    const yStep = niceStep((hi - lo) / 4);
    for (let alt = Math.ceil(lo / yStep) * yStep; alt <= hi; alt += yStep) {
      svg.append(sv('line', { class: 'chart-grid', x1: m.l, x2: W - m.r, y1: Y(alt), y2: Y(alt) }));
      svg.append(sv('text', { class: 'chart-label', x: m.l - 4, y: Y(alt) + 4, 'text-anchor': 'end' }, flText(alt)));
    }
    const tStep = niceStep(tMax / 60 / 8) * 60;
    for (let t = 0; t <= tMax; t += tStep) {
      svg.append(sv('text', { class: 'chart-label', x: X(t), y: H - 5, 'text-anchor': 'middle' }, fmtT(t)));
    }
  }

  // A profile as an SVG path, held level from its last point to the strip's end.
  function profilePath(prof, v) {
    const pts = [...prof];
    if (pts[pts.length - 1].t < v.tMax) pts.push({ t: v.tMax, alt: pts[pts.length - 1].alt });
    return pts.map((p, k) => `${k ? 'L' : 'M'}${v.X(p.t).toFixed(1)},${v.Y(p.alt).toFixed(1)}`).join(' ');
  }

  // The advised (or, before any advisory, nominal) profile; `data-vertical` says how it
  // leaves its level (see verticalOf), `data-level-orders` how many level orders shape it.
  function profileLine(a, v) {
    const first = a.prof[0].alt;
    const last = a.prof[a.prof.length - 1].alt;
    const vertical = verticalOf(a.prof);
    const via = a.levels.length ? ` via ${a.levels.map((o) => flText(o.level_ft)).join(', ')}` : '';
    return sv('path', {
      class: `profile-line${a.locked ? ' locked' : ''}${a.levels.length ? ' level-change' : ''}`, 'data-callsign': a.cs,
      'data-vertical': vertical, 'data-level-orders': a.levels.length, d: profilePath(a.prof, v), stroke: a.color,
    }, sv('title', null, `${a.cs}: ${flText(first)} to ${flText(last)}${via}`));
  }

  // The requested profile of an aircraft the advisory moves vertically, faint and dashed.
  function profileRequested(a, v) {
    return sv('path', { class: 'profile-requested', 'data-callsign': a.cs, d: profilePath(a.nom, v), stroke: a.color },
      sv('title', null, `${a.cs} requested: ${flText(a.nom[0].alt)} to ${flText(a.nom[a.nom.length - 1].alt)}`));
  }

  // A climb/descend order: its level dashed from the order to the next level order (or
  // the end), a triangle, pointing the way it goes, where the aircraft starts it, and
  // the level as a label.
  function levelOrderMark(a, o, next, v) {
    const t = o.t_s;
    const x = v.X(t);
    const y = v.Y(altAt(a.prof, t));
    const up = o.kind === 'climb';
    const fl = flText(o.level_ft);
    const rate = isNum(o.vertical_rate_fpm) ? ` at ${Math.round(o.vertical_rate_fpm)} ft/min` : '';
    const g = sv('g', { class: 'level-order', 'data-callsign': a.cs, 'data-kind': o.kind, 'data-level-ft': o.level_ft, 'data-t-s': t });
    g.append(sv('line', { class: 'level-target', x1: x, x2: v.X(next ? next.t_s : v.tMax), y1: v.Y(o.level_ft), y2: v.Y(o.level_ft), stroke: a.color }));
    g.append(sv('path', {
      class: 'level-mark', fill: a.color,
      d: up ? 'M-5,3 L5,3 L0,-5 Z' : 'M-5,-3 L5,-3 L0,5 Z',
      transform: `translate(${x.toFixed(1)},${y.toFixed(1)})`,
    }));
    // Before the marker, on the side away from the change: the line on from it stays clear.
    g.append(sv('text', { class: 'level-label', x: x - 6, y: up ? y + 13 : y - 6, 'text-anchor': 'end', fill: a.color }, fl));
    g.append(sv('title', null, `${fmtT(t)} ${o.text || `${a.cs} ${up ? 'CLIMB' : 'DESCEND'} TO ${fl}`}${rate}`));
    return g;
  }

  // End labels top to bottom, pushed apart where aircraft end at the same level.
  function profileEndLabels(svg, labels, x) {
    labels.sort((u, w) => u.y - w.y);
    let prevY = -Infinity;
    for (const l of labels) {
      const y = Math.max(l.y, prevY + 11);
      prevY = y;
      svg.append(sv('text', { class: 'profile-label', x, y, fill: l.a.color }, `${l.a.cs} ${flText(l.alt)}`));
    }
  }

  function renderProfileNow(t) {
    const layer = ui.profile.querySelector('#profile-now');
    const v = st.profileView;
    if (!layer || !v) return;
    layer.replaceChildren(sv('line', { class: 'profile-cursor', x1: v.X(t), x2: v.X(t), y1: v.m.t, y2: v.H - v.m.b }));
    for (const a of st.tracks || []) {
      const alt = altAt(a.prof, t);
      if (!isNum(alt)) continue;
      layer.append(sv('circle', { class: 'profile-dot', cx: v.X(t), cy: v.Y(alt), r: 3, fill: a.color }));
    }
  }

  // ------------------------------------------------------------ side panel

  function renderSummary() {
    ui.summaryTitle.textContent = st.picked === LEAST_FUEL ? 'Best advisory' : st.picked === PROBED ? 'Probed plan' : 'Picked plan';
    const dl = ui.summary;
    dl.replaceChildren();
    const a = st.advisory;
    if (!a) {
      dl.append(el('dt', null, 'Advisory'), el('dd', null, 'none yet'));
    } else {
      const sep = st.world ? st.world.sep : DEFAULT_SEPARATION_NM;
      const alt = st.picked !== LEAST_FUEL ? st.alternatives.get(st.picked) : null;
      const rows = [
        ['Plan', st.picked === PROBED ? `probe (${a.solver === 'probe' ? 'the trial orders, the others direct' : 'the completion around the trial'})`
          : alt ? `${alt.label} (alternative #${alt.alternative_seq})` : 'least fuel'],
        ['Advisory', alt ? `beside #${alt.against_seq ?? '—'} at ${fmt(a.elapsed_ms / 1000, 2)} s` : `#${a.seq} at ${fmt(a.elapsed_ms / 1000, 2)} s`],
        ['Solver', `${a.solver}${a.proven_optimal ? ' (proven optimal)' : ''}`],
        ['Found with', discText(a.discretisation)],
        ['Total fuel', `${fmt(a.total_fuel_kg)} kg`],
        ['Extra fuel', `${fmt(a.extra_fuel_kg)} kg`],
        ['Min separation', `${isNum(a.min_separation_nm) ? fmt(a.min_separation_nm, 2) : '—'} NM (required ${sep})`],
      ];
      for (const [k, v] of rows) dl.append(el('dt', null, k), el('dd', null, v));
      const best = isBestEffort(a);
      dl.append(el('dt', null, 'Separated'),
        el('dd', { class: best ? 'best-effort' : 'separated', id: 'separated' }, best ? 'NO — best effort, see losses' : 'yes'));
    }
    renderLosses();
    if (st.cpa) {
      const c = st.cpa;
      dl.append(el('dt', null, 'Closest pair'),
        el('dd', { id: 'closest-pair' }, `${c.a.cs}/${c.b.cs} ${c.d.toFixed(2)} NM at ${fmtT(c.t)}${dAltText(c)}${st.advisory ? '' : ' (direct)'}`));
    }
  }

  // The pairs a best-effort advisory does not keep separated: who, from when to when, and
  // how close horizontally while vertically within the minimum.
  function renderLosses() {
    const root = ui.losses;
    root.replaceChildren();
    const a = st.advisory;
    root.hidden = !isBestEffort(a);
    if (root.hidden) return;
    root.append(el('h2', null, 'Not separated (best effort)'));
    const losses = arr(a.losses);
    if (!losses.length) {
      root.append(el('p', null, 'The advisory is flagged not separated.'));
      return;
    }
    const ul = el('ul', { class: 'loss-list' });
    for (const l of losses) {
      const pair = arr(l.pair).map(String).join('/');
      const min = isNum(l.min_separation_nm) ? `min ${l.min_separation_nm.toFixed(2)} NM` : 'min —';
      ul.append(el('li', { 'data-pair': pair }, el('strong', null, pair), ` ${fmtT(l.from_s)}–${fmtT(l.to_s)} ${min}`));
    }
    root.append(ul);
  }

  function discText(d) {
    if (!d || typeof d !== 'object') return '—';
    return `${d.segments} segments · ${d.max_orders} max orders · granularity ${d.granularity}`;
  }

  function renderDiscretisation() {
    const p = st.progress;
    if (!p) { ui.discretisation.textContent = st.running ? 'waiting…' : '—'; return; }
    const lines = [discText(p.discretisation)];
    let phase = p.phase;
    if (p.phase === 'abandoned' && p.reason) phase += ` (${p.reason})`;
    if (p.improved) phase += ', improved';
    lines.push(`${phase} at ${fmt(p.elapsed_ms / 1000, 2)} s`);
    const tr = Array.isArray(p.trajectories) ? p.trajectories.join(' × ') : '';
    lines.push(`trajectories ${tr || '—'}`);
    lines.push(`nodes ${isNum(p.nodes) ? p.nodes.toLocaleString('en') : '—'} · checks ${isNum(p.compat_checks) ? p.compat_checks.toLocaleString('en') : '—'}`);
    ui.discretisation.replaceChildren(...lines.flatMap((l, i) => (i ? [el('br'), l] : [l])));
    ui.discretisation.dataset.phase = p.phase;
  }

  function renderOrders() {
    const root = ui.orders;
    root.replaceChildren();
    const a = st.advisory;
    if (!a) { root.append(el('p', { class: 'muted' }, 'No advisory yet.')); return; }
    for (const ac of a.aircraft || []) {
      const color = (st.world && st.world.color.get(ac.callsign)) || COLORS[0];
      const swatch = el('span', { class: 'swatch' });
      swatch.style.background = color;
      const req = st.world && st.world.aircraft.find((x) => x.cs === ac.callsign);
      const locked = !!(req && req.locked);
      const sec = el('section', { class: `ac-orders${locked ? ' locked' : ''}`, 'data-callsign': ac.callsign });
      const pm = ac.performance_model;
      sec.append(el('h3', null, swatch, ac.callsign,
        el('span', { class: 'fuel' }, ` ${fmt(ac.fuel_kg, 0)} kg (${ac.extra_fuel_kg >= 0 ? '+' : ''}${fmt(ac.extra_fuel_kg)})`),
        pm && pm.model ? el('span', { class: 'perf-model', title: 'performance model used' }, `${pm.source === 'type' ? '' : `${pm.source} `}${pm.model}`) : null));
      const orders = (ac.orders || []).slice().sort((u, w) => u.t_s - w.t_s);
      if (locked) {
        sec.append(el('p', { class: 'muted' }, 'Locked (not manoeuvrable): keeps its trajectory.'));
      } else if (!orders.length) {
        sec.append(el('p', { class: 'muted' }, req && req.route.length ? 'No orders: continues on its route.' : 'No orders: continue direct to exit.'));
      } else {
        sec.append(el('ol', { class: 'order-list' }, ...orders.map(orderItem)));
      }
      root.append(sec);
    }
  }

  // One order: its time (T+, the UTC time `at` as a tooltip), its phrase, and for a
  // climb/descend its level and rate.
  function orderItem(o) {
    const level = isLevelOrder(o);
    const at = typeof o.at === 'string' ? o.at : null;
    const body = el('span', { class: 'order-body' }, el('span', { class: 'order-text' }, o.text));
    if (level) {
      const rate = isNum(o.vertical_rate_fpm) ? ` at ${Math.round(o.vertical_rate_fpm)} ft/min` : '';
      body.append(' ', el('span', { class: 'order-level' }, `${o.kind === 'climb' ? '↑' : '↓'} ${flText(o.level_ft)}${rate}`));
    }
    return el('li', {
      'data-kind': o.kind,
      'data-waypoint': typeof o.waypoint === 'string' ? o.waypoint : null,
      'data-level-ft': level ? o.level_ft : null,
    }, el('time', { datetime: at, title: at }, fmtT(o.t_s)), ' ', body);
  }

  function renderFuel() {
    const svg = ui.fuelChart;
    svg.replaceChildren();
    const W = 320;
    const H = 150;
    const m = { l: 46, r: 10, t: 22, b: 24 };
    const deadlineMs = (st.world ? st.world.deadline : DEFAULT_DEADLINE_S) * 1000;
    const pts = st.fuel;
    const tMax = Math.max(deadlineMs, ...pts.map((p) => p.t));
    let vMin = Math.min(0, ...pts.map((p) => p.kg));
    let vMax = Math.max(...pts.map((p) => p.kg), 0);
    if (vMax - vMin < 1e-9) vMax = vMin + 1;
    vMax += (vMax - vMin) * 0.1;
    const X = (t) => m.l + (t / tMax) * (W - m.l - m.r);
    const Y = (v) => H - m.b - ((v - vMin) / (vMax - vMin)) * (H - m.t - m.b);
    svg.append(sv('rect', { x: m.l, y: m.t, width: W - m.l - m.r, height: H - m.t - m.b, class: 'chart-bg' }));
    const yStep = niceStep((vMax - vMin) / 4);
    for (let v = Math.ceil(vMin / yStep) * yStep; v <= vMax; v += yStep) {
      svg.append(sv('line', { x1: m.l, x2: W - m.r, y1: Y(v), y2: Y(v), class: 'chart-grid' }));
      svg.append(sv('text', { x: m.l - 4, y: Y(v) + 4, 'text-anchor': 'end', class: 'chart-label' }, String(+v.toFixed(3))));
    }
    const tStep = niceStep(tMax / 1000 / 5);
    for (let t = 0; t <= tMax / 1000 + 1e-9; t += tStep) {
      svg.append(sv('text', { x: X(t * 1000), y: H - 8, 'text-anchor': 'middle', class: 'chart-label' }, `${+t.toFixed(3)}s`));
    }
    svg.append(sv('text', { x: m.l, y: 14, class: 'chart-label' }, 'extra fuel, kg'));
    if (!pts.length) return;
    let d = `M${X(pts[0].t).toFixed(1)},${Y(pts[0].kg).toFixed(1)}`;
    for (let k = 1; k < pts.length; k++) d += ` H${X(pts[k].t).toFixed(1)} V${Y(pts[k].kg).toFixed(1)}`;
    const endT = st.done ? st.done.elapsed_ms : st.running ? performance.now() - st.startedAt : pts[pts.length - 1].t;
    d += ` H${X(Math.min(tMax, Math.max(endT, pts[pts.length - 1].t))).toFixed(1)}`;
    svg.append(sv('path', { d, class: 'chart-line' }));
    for (const p of pts) {
      svg.append(sv('circle', { cx: X(p.t), cy: Y(p.kg), r: 3, class: 'fuel-point' }, sv('title', null, `${fmt(p.t / 1000, 2)} s: ${fmt(p.kg)} kg`)));
    }
    const last = pts[pts.length - 1];
    svg.append(sv('text', { x: W - m.r, y: 14, 'text-anchor': 'end', class: 'chart-value' }, `latest ${fmt(last.kg)} kg`));
  }

  function updateDeadline(ms) {
    const dl = st.world ? st.world.deadline : DEFAULT_DEADLINE_S;
    ui.deadline.max = 1;
    ui.deadline.value = Math.min(1, Math.max(0, ms / (dl * 1000)));
    ui.deadlineLabel.textContent = `${(ms / 1000).toFixed(1)} s / ${dl} s`;
  }

  function renderAll() {
    renderMap();
    renderLosses();
    renderSummary();
    renderOrders();
    renderChoice();
    renderDiscretisation();
    renderFuel();
  }

  // ------------------------------------------------- the controller's choice (issue 24)

  // Beside the least-fuel advisory, the latest `alternative` of each label. One row per
  // distinct plan (labels whose plans have the same orders share a row, the least fuel's
  // included), the least fuel first, then the others ranked as a controller reads them:
  // fewest aircraft moved, then fewest orders, then fuel; MAX_ALTERNATIVES rows shown, the
  // rest folded under "more". The picked plan is what the map, the summary and the orders show.
  const LEAST_FUEL = 'least-fuel';
  const PROBED = 'probe';
  const MAX_ALTERNATIVES = 3;

  function pickedPlan() {
    if (st.picked === PROBED && st.probed) return st.probed;
    const alt = st.picked !== LEAST_FUEL ? st.alternatives.get(st.picked) : null;
    return alt ? alt.advisory : st.latest;
  }

  function showPicked() {
    st.advisory = pickedPlan();
    computeTracks();
    renderMap();
    renderSummary();
    renderOrders();
    renderChoice();
    if (!st.probeEdited) fillProbe();
  }

  function pick(label) {
    st.picked = label;
    st.probeEdited = false;
    showPicked();
  }

  // What makes two plans the same for a controller: every aircraft's orders, as spoken and when.
  function planKey(adv) {
    return JSON.stringify(arr(adv && adv.aircraft).map((a) => [a.callsign,
      arr(a.orders).map((o) => [Math.round(o.t_s), o.text]).sort()]).sort());
  }

  function planCounts(adv) {
    const per = arr(adv && adv.aircraft).map((a) => ({ cs: a.callsign, n: arr(a.orders).length }));
    return { per, moved: per.filter((p) => p.n > 0).length, orders: per.reduce((s, p) => s + p.n, 0) };
  }

  function choiceRows() {
    const rows = [];
    const add = (label, adv) => {
      const key = planKey(adv);
      const same = rows.find((r) => r.key === key);
      if (same) { same.labels.push(label); return; }
      rows.push({ labels: [label], key, adv, ...planCounts(adv) });
    };
    if (st.latest) add(LEAST_FUEL, st.latest);
    const fuel = (a) => (isNum(a.advisory.total_fuel_kg) ? a.advisory.total_fuel_kg : Infinity);
    [...st.alternatives.values()]
      .sort((x, y) => x.aircraft_moved - y.aircraft_moved || x.orders - y.orders || fuel(x) - fuel(y) || x.label.localeCompare(y.label))
      .forEach((a) => add(a.label, a.advisory));
    return rows;
  }

  function renderChoice() {
    const root = ui.choice;
    root.replaceChildren();
    const rows = choiceRows();
    if (!rows.length) { root.append(el('p', { class: 'muted' }, 'No plan yet.')); return; }
    const base = st.latest && isNum(st.latest.total_fuel_kg) ? st.latest.total_fuel_kg : null;
    const head = el('tr', null, ...['', 'plan', 'orders per aircraft', 'orders / aircraft moved', 'fuel vs least fuel']
      .map((h) => el('th', null, h)));
    const table = (list) => el('table', { class: 'choice-table' }, el('thead', null, head.cloneNode(true)),
      el('tbody', null, ...list.map((r) => choiceRow(r, base))));
    root.append(table(rows.slice(0, MAX_ALTERNATIVES + 1)));
    const rest = rows.slice(MAX_ALTERNATIVES + 1);
    if (rest.length) {
      const more = el('details', { class: 'choice-more' }, el('summary', null, `${plural(rest.length, 'more plan', 'more plans')}`), table(rest));
      if (rest.some((r) => r.labels.includes(st.picked))) more.open = true;
      root.append(more);
    }
  }

  function choiceRow(r, base) {
    const picked = r.labels.includes(st.picked);
    const id = `pick-${r.labels[0]}`;
    const radio = el('input', { type: 'radio', name: 'pick', id, value: r.labels[0] });
    radio.checked = picked;
    radio.addEventListener('change', () => pick(r.labels[0]));
    const fuel = base !== null && isNum(r.adv.total_fuel_kg) ? r.adv.total_fuel_kg - base : null;
    const perAc = r.per.map((p) => el('span', { class: 'per-ac', 'data-callsign': p.cs, 'data-orders': p.n }, `${p.cs} ${p.n}`));
    return el('tr', { 'data-labels': r.labels.join(' '), 'data-picked': String(picked), 'data-moved': r.moved, 'data-orders': r.orders },
      el('td', null, radio),
      el('td', null, el('label', { for: id, class: 'plan-label' }, r.labels.join(' = '))),
      el('td', null, ...perAc.flatMap((s, k) => (k ? [' · ', s] : [s]))),
      el('td', { class: 'num' }, `${r.orders} / ${r.moved}`),
      el('td', { class: 'num', 'data-extra-kg': fuel === null ? null : fuel.toFixed(3) },
        fuel === null ? '—' : `${fuel >= 0 ? '+' : ''}${fmt(fuel)} kg`));
  }

  // ------------------------------------------------------------ the probe (issue 24)

  // An order of an advisory as the probe takes it back (`TrialOrder`: its effect, not its words).
  const TRIAL_FIELDS = ['t_s', 'kind', 'turn_direction', 'turn_deg', 'speed_kt', 'waypoint', 'level_ft'];
  function trialOf(adv) {
    const locked = new Set(st.world ? st.world.aircraft.filter((a) => a.locked).map((a) => a.cs) : []);
    return arr(adv && adv.aircraft).filter((a) => arr(a.orders).length && !locked.has(a.callsign))
      .map((a) => ({
        callsign: a.callsign,
        orders: arr(a.orders).map((o) => Object.fromEntries(TRIAL_FIELDS.filter((f) => o[f] !== undefined && o[f] !== null).map((f) => [f, o[f]]))),
      }));
  }

  function fillProbe() {
    ui.probeOrders.value = st.advisory ? JSON.stringify(trialOf(st.advisory), null, 1) : '';
  }

  async function probe() {
    const result = ui.probeResult;
    result.hidden = false;
    result.replaceChildren(el('p', { class: 'muted' }, 'Probing…'));
    delete result.dataset.separated;
    result.dataset.state = 'probing';
    let conflict = null;
    let orders = null;
    try { conflict = JSON.parse(ui.request.value); } catch (_) { conflict = st.req; }
    try { orders = JSON.parse(ui.probeOrders.value || '[]'); } catch (e) {
      result.replaceChildren(el('p', { class: 'probe-error' }, `The trial orders are not JSON: ${e.message}`));
      result.dataset.state = 'error';
      return;
    }
    const body = JSON.stringify({ conflict, orders, complete: ui.probeComplete.checked });
    try {
      const resp = await fetch('/v1/probe', { method: 'POST', headers: withToken({ 'Content-Type': 'application/json', Accept: 'application/json' }), body });
      if (!resp.ok) {
        result.replaceChildren(el('div', { class: 'probe-error' }, ...(await problemNodes(resp))));
        result.dataset.state = 'error';
        return;
      }
      renderProbe(await resp.json());
    } catch (e) {
      result.replaceChildren(el('p', { class: 'probe-error' }, `Network error: ${String(e && e.message ? e.message : e)}`));
      result.dataset.state = 'error';
    }
  }

  function renderProbe(r) {
    const root = ui.probeResult;
    root.dataset.state = 'answered';
    root.dataset.separated = String(!!r.separated);
    const dl = el('dl', { class: 'summary' });
    const row = (k, v, attrs) => dl.append(el('dt', null, k), el('dd', attrs || null, v));
    row('Separated', r.separated ? 'yes' : `NO — ${plural(arr(r.losses).length, 'loss', 'losses')}`, { class: r.separated ? 'separated' : 'best-effort', id: 'probe-separated' });
    row('Min separation', `${isNum(r.min_separation_nm) ? fmt(r.min_separation_nm, 2) : '—'} NM`);
    row('Total fuel', `${fmt(r.total_fuel_kg)} kg`);
    row('Extra fuel', `${fmt(r.extra_fuel_kg)} kg over the direct flights`);
    root.replaceChildren(dl);
    if (arr(r.losses).length) {
      root.append(el('ul', { class: 'loss-list probe-losses' }, ...arr(r.losses).map((l) => {
        const pair = arr(l.pair).map(String).join('/');
        const min = isNum(l.min_separation_nm) ? `min ${l.min_separation_nm.toFixed(2)} NM` : 'min —';
        return el('li', { 'data-pair': pair, 'data-from-s': l.from_s, 'data-to-s': l.to_s },
          el('strong', null, pair), ` ${fmtT(l.from_s)}–${fmtT(l.to_s)} ${min}`);
      })));
    }
    const c = r.completion;
    if (c) {
      const sec = el('div', { class: 'probe-completion', 'data-found': String(!!c.found) });
      if (!c.found) {
        sec.append(el('p', { class: 'muted' }, `No completion found${c.stopped ? ` (stopped: ${c.stopped})` : ''}.`));
      } else {
        sec.append(el('p', null, el('strong', null, 'Completion'), ` (the others around the trial): ${isNum(c.extra_fuel_kg) ? `${c.extra_fuel_kg >= 0 ? '+' : ''}${fmt(c.extra_fuel_kg)} kg` : '—'}`));
        for (const a of arr(c.advisory && c.advisory.aircraft)) {
          const orders = arr(a.orders);
          sec.append(el('p', { class: 'mono', 'data-callsign': a.callsign }, `${a.callsign}: `,
            orders.length ? orders.map((o) => `${fmtT(o.t_s)} ${o.text}`).join('; ') : 'no orders'));
        }
      }
      root.append(sec);
    }
    const show = (label, adv) => {
      const b = el('button', { type: 'button', class: 'probe-show', 'data-show': label }, label === 'flown' ? 'Show the trial on the map' : 'Show the completion on the map');
      b.addEventListener('click', () => { st.picked = PROBED; st.probed = adv; showPicked(); });
      return b;
    };
    const buttons = el('div', { class: 'buttons' }, r.flown ? show('flown', r.flown) : null, c && c.found && c.advisory ? show('completion', c.advisory) : null);
    root.append(buttons);
  }

  // The aircraft an order can be added for: the request's, locked ones left out.
  function fillProbeCallsigns() {
    const keep = ui.probeCallsign.value;
    const list = st.world ? st.world.aircraft.filter((a) => !a.locked).map((a) => a.cs) : [];
    ui.probeCallsign.replaceChildren(...list.map((cs) => el('option', { value: cs }, cs)));
    if (list.includes(keep)) ui.probeCallsign.value = keep;
  }

  // One order from the add form, as a `TrialOrder`, or an Error saying what is wrong.
  function formOrder() {
    const t = ui.probeT.value.trim() === '' ? NaN : +ui.probeT.value;
    if (!Number.isFinite(t)) return new Error('give the order a time, s after T+0');
    const kind = ui.probeKind.value;
    const v = ui.probeValue.value.trim();
    const o = { t_s: t, kind };
    if (kind === 'turn') {
      const m = v.match(/^([LR])\s*(\d+(?:\.\d+)?)$/i);
      if (!m) return new Error('a turn is L or R and degrees: L20, R15');
      o.turn_direction = m[1].toUpperCase() === 'L' ? 'left' : 'right';
      o.turn_deg = +m[2];
    } else if (kind === 'speed') {
      if (!/^\d+(\.\d+)?$/.test(v)) return new Error('a speed is a true airspeed in kt: 430');
      o.speed_kt = +v;
    } else if (kind === 'climb' || kind === 'descend') {
      const m = v.match(/^(FL)?\s*(\d+)$/i);
      if (!m) return new Error('a level is FL370 or feet: 37000');
      o.level_ft = m[1] ? +m[2] * 100 : +m[2];
    } else if (v) {
      o.waypoint = v;
    }
    return o;
  }

  // Adds the form's order to the trial JSON: to that aircraft's orders, in time order.
  function addProbeOrder() {
    ui.probeHint.hidden = true;
    const o = formOrder();
    let trial = null;
    try { trial = JSON.parse(ui.probeOrders.value || '[]'); } catch (_) { trial = null; }
    const why = o instanceof Error ? o.message : !Array.isArray(trial) ? 'the trial orders are not a JSON list' : !ui.probeCallsign.value ? 'no aircraft to give it to' : null;
    if (why) {
      ui.probeHint.textContent = why;
      ui.probeHint.hidden = false;
      return;
    }
    const cs = ui.probeCallsign.value;
    let mine = trial.find((x) => x && x.callsign === cs);
    if (!mine) { mine = { callsign: cs, orders: [] }; trial.push(mine); }
    mine.orders = arr(mine.orders).concat([o]).sort((u, w) => u.t_s - w.t_s);
    ui.probeOrders.value = JSON.stringify(trial, null, 1);
    st.probeEdited = true;
  }

  // ---------------------------------------------------------------- errors

  // What the service accepted but corrected (e.g. a ground speed disagreeing with the
  // airspeed through the wind), from the 201 response.
  function showWarnings(list) {
    ui.warnings.replaceChildren();
    const items = arr(list).filter((w) => w && typeof w === 'object');
    ui.warnings.hidden = !items.length;
    if (!items.length) return;
    const ul = el('ul', null);
    for (const w of items) ul.append(el('li', null, el('code', null, String(w.pointer ?? '')), ' ', String(w.message ?? '')));
    ui.warnings.append(el('strong', null, 'Warnings'), ul);
  }

  function clearError() {
    ui.error.hidden = true;
    ui.error.replaceChildren();
  }

  function showError(...nodes) {
    ui.error.hidden = false;
    ui.error.append(el('div', { class: 'error-item' }, ...nodes));
  }

  async function showHttpError(resp) {
    showError(...(await problemNodes(resp)));
  }

  // The problem details of an error response as display nodes: status, title, detail, the
  // pointer and reason of every error, and Retry-After.
  async function problemNodes(resp) {
    const ct = (resp.headers.get('Content-Type') || '').toLowerCase();
    let body = null;
    let text = '';
    try { text = await resp.text(); } catch (_) { /* ignore */ }
    if (ct.includes('json')) { try { body = JSON.parse(text); } catch (_) { body = null; } }
    const head = el('strong', null, `HTTP ${resp.status}${resp.statusText ? ' ' + resp.statusText : ''}`);
    const parts = [head];
    if (body && typeof body === 'object') {
      if (body.title) parts.push(el('div', { class: 'problem-title' }, String(body.title)));
      if (body.detail) parts.push(el('div', { class: 'problem-detail' }, String(body.detail)));
      if (Array.isArray(body.errors) && body.errors.length) {
        const ul = el('ul', { class: 'problem-errors' });
        for (const e of body.errors) {
          ul.append(el('li', null, el('code', null, String(e && e.pointer != null ? e.pointer : '')), ' ', String((e && e.reason) || '')));
        }
        parts.push(ul);
      }
    } else if (text) {
      parts.push(el('div', { class: 'problem-detail' }, text.slice(0, 500)));
    }
    if (resp.status === 503) {
      const ra = resp.headers.get('Retry-After');
      parts.push(el('div', { class: 'retry' }, ra ? `Service saturated or draining: retry after ${ra} s (Retry-After).` : 'Service saturated or draining: retry later.'));
    }
    return parts;
  }

  // ------------------------------------------------------------------- SSE

  // Minimal server-sent events parser over a fetch() body (EventSource cannot POST).
  async function readSse(body, onEvent) {
    const reader = body.getReader();
    const dec = new TextDecoder();
    let buf = '';
    let data = [];
    let event = '';
    let id = null;
    const dispatch = () => {
      if (data.length) onEvent({ event: event || 'message', data: data.join('\n'), id });
      data = [];
      event = '';
    };
    const line = (l) => {
      if (l === '') { dispatch(); return; }
      if (l[0] === ':') return;
      const c = l.indexOf(':');
      const field = c < 0 ? l : l.slice(0, c);
      let value = c < 0 ? '' : l.slice(c + 1);
      if (value[0] === ' ') value = value.slice(1);
      if (field === 'event') event = value;
      else if (field === 'data') data.push(value);
      else if (field === 'id') id = value;
    };
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      buf += dec.decode(value, { stream: true });
      for (;;) {
        const i = buf.search(/[\r\n]/);
        if (i < 0) break;
        if (buf[i] === '\r' && i === buf.length - 1) break; // maybe \r\n split across chunks
        const n = buf[i] === '\r' && buf[i + 1] === '\n' ? 2 : 1;
        line(buf.slice(0, i));
        buf = buf.slice(i + n);
      }
    }
    buf += dec.decode();
    if (buf) for (const l of buf.split(/\r\n|\r|\n/)) line(l);
    dispatch();
  }

  function handleEvent(ev) {
    let d;
    try { d = JSON.parse(ev.data); } catch (e) {
      showError(`Unreadable ${ev.event} event: ${e.message}`);
      return;
    }
    switch (ev.event) {
      case 'advisory':
        st.latest = d;
        st.count += 1;
        if (isNum(d.elapsed_ms) && isNum(d.extra_fuel_kg)) st.fuel.push({ t: d.elapsed_ms, kg: d.extra_fuel_kg });
        showPicked();
        renderFuel();
        setStatus('running', `Running — ${plural(st.count, 'advisory', 'advisories')}${isBestEffort(d) ? ' (best effort: NOT separated)' : ''}`);
        ui.status.dataset.bestEffort = String(isBestEffort(d));
        break;
      case 'alternative':
        if (d && typeof d.label === 'string' && d.advisory) {
          st.alternatives.set(d.label, d);
          if (st.picked === d.label) showPicked();
          else renderChoice();
        }
        break;
      case 'progress':
        st.progress = d;
        renderDiscretisation();
        break;
      case 'done': {
        st.done = d;
        const n = isNum(d.advisories) ? d.advisories : st.count;
        const ms = isNum(d.elapsed_ms) ? d.elapsed_ms : performance.now() - st.startedAt;
        updateDeadline(ms);
        const best = isBestEffort(st.advisory);
        setStatus('done', `Done: ${d.reason} — ${plural(n, 'advisory', 'advisories')}${best ? ' (best effort: NOT separated)' : ''}`);
        ui.status.dataset.bestEffort = String(best);
        renderFuel();
        break;
      }
      case 'error':
        showError(el('strong', null, 'Solver error: '), String(d && d.message));
        break;
      case 'warning':
        // An advisory the independent check refused: not shown on the map, said why.
        showError(el('strong', null, 'Advisory refused by the check: '),
          `${String(d && d.check)}: ${String(d && d.message)}`);
        break;
      default:
        break;
    }
  }

  // --------------------------------------------------------------- resolve

  // The access token (issue 22): typed once, kept in sessionStorage (this tab only, gone
  // when it closes), sent as a bearer header on every call that needs it.
  const TOKEN_KEY = 'lumberjack.token';
  function currentToken() {
    const input = $('#token');
    const typed = input ? input.value.trim() : '';
    try {
      if (typed) sessionStorage.setItem(TOKEN_KEY, typed);
      return typed || sessionStorage.getItem(TOKEN_KEY) || '';
    } catch (_) {
      return typed;
    }
  }
  function withToken(headers) {
    const token = currentToken();
    return token ? Object.assign({}, headers, { Authorization: `Bearer ${token}` }) : headers;
  }
  (function restoreToken() {
    const input = $('#token');
    try {
      const kept = sessionStorage.getItem(TOKEN_KEY);
      if (input && kept) input.value = kept;
    } catch (_) { /* storage refused: the field alone */ }
  })();

  function setRunning(on) {
    st.running = on;
    ui.resolve.disabled = on;
    ui.cancel.disabled = !on;
    ui.example.disabled = on;
    ui.file.disabled = on;
    ui.request.readOnly = on;
    if (on) {
      st.startedAt = performance.now();
      clearInterval(st.timer);
      st.timer = setInterval(() => {
        if (!st.done) updateDeadline(performance.now() - st.startedAt);
        if (st.fuel.length && !st.done) renderFuel();
      }, 100);
    } else {
      clearInterval(st.timer);
      st.timer = null;
    }
  }

  async function resolve() {
    if (st.running) return;
    clearTimeout(parseTimer);
    clearError();
    showWarnings([]);
    const body = ui.request.value;
    let req = null;
    try { req = JSON.parse(body); } catch (_) { req = null; }
    if (req && typeof req === 'object' && !Array.isArray(req)) setRequest(req);
    else { st.req = null; st.world = null; resetResults(); renderAll(); }
    const ctrl = new AbortController();
    st.controller = ctrl;
    setRunning(true);
    renderDiscretisation();
    setStatus('running', 'Submitting…');
    let gotDone = false;
    try {
      let resp = await fetch('/v1/conflicts', {
        method: 'POST',
        headers: withToken({ 'Content-Type': 'application/json', Accept: 'text/event-stream' }),
        body,
        signal: ctrl.signal,
      });
      if (!resp.ok) {
        await showHttpError(resp);
        setStatus('error', `Error: HTTP ${resp.status}`);
        return;
      }
      st.conflictUrl = resp.headers.get('Location');
      const ct = (resp.headers.get('Content-Type') || '').toLowerCase();
      if (!ct.includes('text/event-stream')) {
        // The server answered 201 Created: follow its event stream instead.
        const created = await resp.json();
        showWarnings(created.warnings);
        st.conflictUrl = (created.links && created.links.self) || st.conflictUrl;
        const events = (created.links && created.links.events) || `/v1/conflicts/${encodeURIComponent(created.id)}/events`;
        resp = await fetch(events, { headers: withToken({ Accept: 'text/event-stream' }), signal: ctrl.signal });
        if (!resp.ok) {
          await showHttpError(resp);
          setStatus('error', `Error: HTTP ${resp.status}`);
          return;
        }
      }
      st.startedAt = performance.now();
      setStatus('running', 'Running — 0 advisories');
      await readSse(resp.body, (ev) => {
        if (ev.event === 'done') gotDone = true;
        handleEvent(ev);
      });
      if (!gotDone) {
        showError('The event stream ended before the done event.');
        setStatus('error', `Stream ended — ${plural(st.count, 'advisory', 'advisories')}`);
      }
    } catch (e) {
      if (ctrl.signal.aborted) {
        if (!gotDone) setStatus('cancelled', `Cancelled — ${plural(st.count, 'advisory', 'advisories')}`);
      } else {
        showError(el('strong', null, 'Network error: '), String(e && e.message ? e.message : e));
        setStatus('error', 'Error: network');
      }
    } finally {
      setRunning(false);
      st.controller = null;
      renderDiscretisation();
    }
  }

  function cancel() {
    if (!st.controller) return;
    if (st.conflictUrl) {
      fetch(st.conflictUrl, { method: 'DELETE', headers: withToken({}) }).catch(() => {});
    }
    st.controller.abort();
  }

  // --------------------------------------------------------------- inputs

  async function loadExamples() {
    try {
      const resp = await fetch('/v1/examples', { headers: { Accept: 'application/json' } });
      if (!resp.ok) { await showHttpError(resp); return; }
      const list = await resp.json();
      for (const ex of list) {
        const label = ex.title ? `${ex.name} — ${ex.title}` : ex.name;
        ui.example.append(el('option', { value: ex.name }, `${label} (${plural(ex.aircraft, 'aircraft', 'aircraft')})`));
      }
    } catch (e) {
      showError(el('strong', null, 'Could not load examples: '), String(e.message || e));
    }
  }

  async function loadExample(name) {
    if (!name) return;
    clearError();
    try {
      const resp = await fetch(`/v1/examples/${encodeURIComponent(name)}`, { headers: { Accept: 'application/json' } });
      if (!resp.ok) { await showHttpError(resp); return; }
      const req = await resp.json();
      ui.request.value = JSON.stringify(req, null, 2);
      ui.requestHint.hidden = true;
      setRequest(req);
      setStatus('idle', `Loaded example ${name}`);
    } catch (e) {
      showError(el('strong', null, `Could not load example ${name}: `), String(e.message || e));
    }
  }

  let parseTimer = null;
  function onRequestEdited() {
    clearTimeout(parseTimer);
    parseTimer = setTimeout(() => {
      if (st.running) return;
      const text = ui.request.value.trim();
      if (!text) { ui.requestHint.hidden = true; return; }
      try {
        const req = JSON.parse(text);
        if (!req || typeof req !== 'object' || Array.isArray(req)) throw new Error('expected a JSON object');
        ui.requestHint.hidden = true;
        setRequest(req);
      } catch (e) {
        ui.requestHint.hidden = false;
        ui.requestHint.textContent = `Not valid JSON yet: ${e.message}`;
      }
    }, 250);
  }

  function togglePlay() {
    if (st.playTimer) {
      clearInterval(st.playTimer);
      st.playTimer = null;
      ui.play.textContent = '▶ Play';
      return;
    }
    if (+ui.time.value >= +ui.time.max) ui.time.value = '0';
    ui.play.textContent = '❚❚ Pause';
    const stepS = Math.max(1, Math.round(+ui.time.max / 300)); // whole replay in ~15 s
    st.playTimer = setInterval(() => {
      const t = Math.min(+ui.time.max, +ui.time.value + stepS);
      ui.time.value = String(t);
      renderNow();
      if (t >= +ui.time.max) togglePlay();
    }, 50);
  }

  ui.example.addEventListener('change', () => loadExample(ui.example.value));
  ui.request.addEventListener('input', onRequestEdited);
  ui.request.addEventListener('keydown', (e) => {
    if (e.key === 'Enter' && (e.ctrlKey || e.metaKey)) { e.preventDefault(); resolve(); }
  });
  ui.file.addEventListener('change', async () => {
    const f = ui.file.files && ui.file.files[0];
    if (!f) return;
    ui.request.value = await f.text();
    ui.example.value = '';
    onRequestEdited();
  });
  ui.resolve.addEventListener('click', resolve);
  ui.probe.addEventListener('click', probe);
  ui.probeAdd.addEventListener('click', addProbeOrder);
  ui.probeLoad.addEventListener('click', () => { st.probeEdited = false; fillProbe(); });
  ui.probeOrders.addEventListener('input', () => { st.probeEdited = true; });
  ui.cancel.addEventListener('click', cancel);
  ui.time.addEventListener('input', renderNow);
  ui.play.addEventListener('click', togglePlay);
  ui.gotoCpa.addEventListener('click', () => {
    if (!st.cpa) return;
    ui.time.value = String(Math.round(st.cpa.t));
    renderNow();
  });
  if (typeof ResizeObserver === 'function') {
    let raf = 0;
    new ResizeObserver(() => {
      cancelAnimationFrame(raf);
      raf = requestAnimationFrame(() => renderMap());
    }).observe(ui.mapWrap);
  } else {
    window.addEventListener('resize', () => renderMap());
  }

  renderAll();
  loadExamples();
})();
