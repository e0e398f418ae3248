// pbi run report: the timeline and the 3-D replay (three.js, inlined by pbi.report.page).
// No network: three.js and the replay's data come from <script> elements of this page.
"use strict";

(function () {
  const runData = JSON.parse(document.getElementById("run-data").textContent);
  const video = document.getElementById("video");
  const steps = runData.steps || [];
  const status = document.documentElement.dataset;
  let replay = null; // set once the replay is drawn
  let seeking = false; // the page moved the video: its "seeked" event is no news to the replay
  function seekVideo(t) {
    if (!video || !Number.isFinite(t)) return;
    try { seeking = true; video.currentTime = t; } catch (e) { seeking = false; }
  }

  function stepAt(t) {
    let found = null;
    for (const s of steps) {
      if (s.t0 != null && t + 1e-6 >= s.t0) found = s;
    }
    return found;
  }

  function markCurrent(step) {
    for (const li of document.querySelectorAll("#timeline li.step")) {
      li.classList.toggle("current", step != null && li.dataset.step === String(step.step));
    }
  }

  function seek(t, scroll) {
    if (replay) replay.seekTime(t);
    seekVideo(t);
    const step = stepAt(t);
    markCurrent(step);
    if (scroll && step) {
      const art = document.getElementById("step-" + step.step);
      for (const a of document.querySelectorAll("article.detail")) {
        a.classList.toggle("current", a === art);
      }
    }
  }

  for (const li of document.querySelectorAll("#timeline li.step")) {
    li.addEventListener("click", () => {
      const t = parseFloat(li.dataset.t0);
      if (Number.isFinite(t)) seek(t, true);
      const art = document.getElementById("step-" + li.dataset.step);
      if (art) art.scrollIntoView({ behavior: "smooth", block: "start" });
    });
  }
  for (const b of document.querySelectorAll("button.seek")) {
    b.addEventListener("click", () => {
      seek(parseFloat(b.dataset.t0), true);
      document.getElementById("media").scrollIntoView({ behavior: "smooth" });
    });
  }

  const dataEl = document.getElementById("replay-data");
  if (!dataEl) { status.replay = "none"; return; }

  function decode(id) {
    const bin = atob(document.getElementById(id).textContent);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new TextDecoder().decode(bytes);
  }

  function floats(b64) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Float32Array(bytes.buffer);
  }

  // three.js is ES modules (three.module.js imports ./three.core.js): both are loaded from
  // blob URLs, the module's import pointed at the core's blob.
  async function loadThree() {
    const js = (text) => URL.createObjectURL(new Blob([text], { type: "text/javascript" }));
    const core = js(decode("three-core"));
    const module = decode("three-module").split("'./three.core.js'").join(JSON.stringify(core));
    return import(js(module));
  }

  function buildReplay(THREE, data) {
    const canvas = document.getElementById("replay");
    const renderer = new THREE.WebGLRenderer({ canvas, antialias: true,
                                               preserveDrawingBuffer: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0xdfe4ea);
    scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(0.6, -0.3, 2.5);
    scene.add(sun);
    const camera = new THREE.PerspectiveCamera(45, 4 / 3, 0.02, 20);
    camera.up.set(0, 0, 1);
    const target = new THREE.Vector3(0.42, 0.0, 0.3);
    // the overview camera's direction to begin with, farther out: the raised hand in view
    const view = { az: Math.atan2(-1.05, 1.55 - 0.45), el: 0.42, dist: 2.5 };

    const geo = data.geometry;
    const groups = {};
    const group = (b) => {
      if (!groups[b]) { groups[b] = new THREE.Group(); scene.add(groups[b]); }
      return groups[b];
    };
    const zUp = new THREE.Matrix4().makeRotationX(Math.PI / 2); // three's Y axis to MuJoCo's z
    for (const g of geo.geoms) {
      const s = g.size;
      let shape;
      if (g.type === "box") shape = new THREE.BoxGeometry(2 * s[0], 2 * s[1], 2 * s[2]);
      else if (g.type === "cylinder") shape = new THREE.CylinderGeometry(s[0], s[0], 2 * s[1], 32).applyMatrix4(zUp);
      else if (g.type === "capsule") shape = new THREE.CapsuleGeometry(s[0], 2 * s[1], 6, 16).applyMatrix4(zUp);
      else if (g.type === "sphere") shape = new THREE.SphereGeometry(s[0], 20, 14);
      else if (g.type === "ellipsoid") shape = new THREE.SphereGeometry(1, 20, 14).scale(s[0], s[1], s[2]);
      else if (g.type === "plane") shape = new THREE.PlaneGeometry(2 * (s[0] || 3), 2 * (s[1] || 3));
      else continue;
      const [r, gr, b, a] = g.rgba;
      const mat = new THREE.MeshLambertMaterial({ color: new THREE.Color(r, gr, b),
                                                  transparent: a < 1, opacity: a });
      const mesh = new THREE.Mesh(shape, mat);
      mesh.position.set(g.pos[0], g.pos[1], g.pos[2]);
      mesh.quaternion.set(g.quat[1], g.quat[2], g.quat[3], g.quat[0]);
      group(g.body).add(mesh);
    }
    for (const [b, pose] of Object.entries(geo.static_bodies)) {
      const grp = group(b);
      grp.position.set(pose.pos[0], pose.pos[1], pose.pos[2]);
      grp.quaternion.set(pose.quat[1], pose.quat[2], pose.quat[3], pose.quat[0]);
    }
    const n = data.frames, bodies = data.bodies, nb = bodies.length;
    const time = floats(data.time_s), pos = floats(data.pos), quat = floats(data.quat);

    function resize() {
      const w = canvas.clientWidth || 560, h = canvas.clientHeight || 420;
      renderer.setSize(w, h, false);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
    }
    function place() {
      const c = Math.cos(view.el);
      camera.position.set(target.x + view.dist * c * Math.cos(view.az),
                          target.y + view.dist * c * Math.sin(view.az),
                          target.z + view.dist * Math.sin(view.el));
      camera.lookAt(target);
    }
    let frame = 0;
    function show(k) {
      frame = Math.max(0, Math.min(n - 1, k | 0));
      for (let j = 0; j < nb; j++) {
        const grp = groups[bodies[j]];
        if (!grp) continue;
        const p = 3 * (frame * nb + j), q = 4 * (frame * nb + j);
        grp.position.set(pos[p], pos[p + 1], pos[p + 2]);
        grp.quaternion.set(quat[q + 1], quat[q + 2], quat[q + 3], quat[q]);
      }
      place();
      renderer.render(scene, camera);
      scrub.value = String(frame);
      const s = stepAt(time[frame]);
      clock.textContent = `t = ${time[frame].toFixed(2)} s` +
        (s ? ` · step ${s.step}: ${s.action || "no action"}` : " · start");
      markCurrent(s);
    }
    function frameAt(t) { // the last frame at or before t (times are increasing)
      let lo = 0, hi = n - 1;
      while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (time[mid] <= t + 1e-6) lo = mid; else hi = mid - 1; }
      return lo;
    }
    function frameFrom(t) { // the first frame at or after t: a step's start shows that step
      const k = frameAt(t);
      return k < n - 1 && time[k] < t - 1e-6 ? k + 1 : k;
    }

    const scrub = document.getElementById("scrub"), clock = document.getElementById("clock");
    const play = document.getElementById("play"), speed = document.getElementById("speed");
    scrub.max = String(n - 1);
    scrub.addEventListener("input", () => {
      show(parseInt(scrub.value, 10));
      if (video && video.paused) seekVideo(time[frame]);
    });
    let playing = false, last = 0, simT = 0;
    function tick(now) {
      if (!playing) return;
      if (video && !video.paused) simT = video.currentTime; // follow the video while it plays
      else simT += (now - last) / 1000 * parseFloat(speed.value);
      last = now;
      show(frameAt(simT));
      if (frame >= n - 1) { playing = false; play.textContent = "▶"; return; }
      requestAnimationFrame(tick);
    }
    play.addEventListener("click", () => {
      playing = !playing;
      play.textContent = playing ? "❚❚" : "▶";
      if (playing) { simT = time[frame] >= time[n - 1] ? 0 : time[frame]; last = performance.now(); requestAnimationFrame(tick); }
    });
    if (video) {
      video.addEventListener("play", () => {
        if (!playing) { playing = true; play.textContent = "❚❚"; last = performance.now(); requestAnimationFrame(tick); }
      });
      video.addEventListener("seeked", () => {
        if (seeking) { seeking = false; return; }
        if (video.paused) show(frameAt(video.currentTime));
      });
    }
    let drag = null;
    canvas.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
    canvas.addEventListener("pointerup", () => { drag = null; });
    canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      view.az -= (e.clientX - drag[0]) * 0.01;
      view.el = Math.max(-0.2, Math.min(1.5, view.el + (e.clientY - drag[1]) * 0.01));
      drag = [e.clientX, e.clientY];
      show(frame);
    });
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      view.dist = Math.max(0.4, Math.min(6, view.dist * Math.exp(e.deltaY * 0.001)));
      show(frame);
    }, { passive: false });
    window.addEventListener("resize", () => { resize(); show(frame); });
    resize();
    show(0);
    return { frames: n, show, seekTime: (t) => show(frameFrom(t)), renderer };
  }

  loadThree().then((THREE) => {
    const data = JSON.parse(dataEl.textContent);
    replay = buildReplay(THREE, data);
    window.pbiReplay = replay;
    status.replay = "drawn";
  }).catch((err) => {
    status.replay = "failed";
    const c = document.getElementById("replay");
    if (c) c.insertAdjacentHTML("afterend", `<p class="missing">The 3-D replay could not start: ${String(err)}</p>`);
    console.warn("pbi replay:", err);
  });
})();
