// The review page's viewer: reads the inlined #review-data, draws one scene at a time
// with three.js (global THREE, inlined before this script), and keeps the 3D view, the
// hierarchy tree and the least-confident queue on one selection. State a test can read
// is mirrored on #review's data-* attributes.
(function () {
  "use strict";
  const root = document.getElementById("review");
  const data = JSON.parse(document.getElementById("review-data").textContent);
  const $ = (id) => document.getElementById(id);
  const QUEUE_SHOWN = 500;
  // Architecture that hides the room from a camera outside it: faint (the ceiling hidden)
  // unless asked for, or selected.
  const ENCLOSING = new Set(["wall", "door", "window", "ceiling"]);

  // --- the collection's nodes, numbered in tree order across scenes -------------------
  const nodes = [];
  data.scenes.forEach((scene, s) => {
    scene.owner = new Array(scene.meshes.length).fill(null);
    const walk = (n, parent) => {
      const node = {
        id: nodes.length, scene: s, label: n.label, parent, children: [], meshes: [],
        confidence: typeof n.confidence === "number" ? n.confidence : null,
        parsedAs: n.parsed_as || null, alternatives: n.alternatives || [], prim: n.prim || null,
        isObject: !n.children, el: null,
      };
      nodes.push(node);
      if (n.children) {
        for (const c of n.children) {
          const child = walk(c, node);
          node.children.push(child);
          for (const m of child.meshes) node.meshes.push(m);
        }
      } else {
        node.meshes = n.meshes.slice();
        for (const m of n.meshes) scene.owner[m] = node;
      }
      return node;
    };
    scene.rootNode = walk(scene.root, null);
  });

  const colorOf = (label) => data.colors[label] || "#9e9e9e";
  const confClass = (c) => (c === null ? "none" : c < 0.5 ? "low" : c < 0.8 ? "mid" : "high");
  const confText = (c) => (c === null ? "–" : c.toFixed(2));
  const el = (tag, cls, text) => {
    const e = document.createElement(tag);
    if (cls) e.className = cls;
    if (text !== undefined) e.textContent = text;
    return e;
  };
  const badge = (c) => el("span", "conf " + confClass(c), confText(c));
  // A node left `unknown` carries the confidence of the label it was parsed as; `unknown`
  // is wrong when that label is right, so the confidence shown for what is written is one
  // minus it, and the queue ranks by the chance that the label written is wrong.
  const written = (n) => (n.confidence === null ? null : n.label === "unknown" && n.parsedAs ? 1 - n.confidence : n.confidence);
  const doubt = (n) => 1 - written(n);
  const chain = (node) => {
    const out = [];
    for (let n = node; n; n = n.parent) out.unshift(n);
    return out;
  };
  const labelOf = (n) => n.label + (n.parsedAs ? " (parsed as " + n.parsedAs + " " + confText(n.confidence) + ")" : "");

  // --- 3D view -----------------------------------------------------------------------
  const host = $("canvas-host");
  const probe = document.createElement("canvas");
  const webgl = !!(probe.getContext("webgl2") || probe.getContext("webgl"));
  let renderer = null, camera = null, controls = null, world = null, group = null;
  let meshes = [];
  const raycaster = new THREE.Raycaster();
  if (webgl) {
    renderer = new THREE.WebGLRenderer({ antialias: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    host.appendChild(renderer.domElement);
    world = new THREE.Scene();
    world.background = new THREE.Color(0xf6f5f1);
    const sky = new THREE.HemisphereLight(0xffffff, 0x8a8a80, 2.2);
    sky.position.set(0, 0, 1);
    world.add(sky);
    const sun = new THREE.DirectionalLight(0xffffff, 1.4);
    sun.position.set(0.4, -0.7, 1.0);
    world.add(sun);
    camera = new THREE.PerspectiveCamera(45, 1, 0.01, 1000);
    camera.up.set(0, 0, 1); // the canonical frame is Z up
    controls = new THREE.OrbitControls(camera, renderer.domElement);
    controls.addEventListener("change", draw);
    new ResizeObserver(resize).observe(host);
  } else {
    $("notice").textContent = "This browser has no WebGL: the 3D view is off; the tree and the queue work.";
  }

  function draw() {
    if (renderer) renderer.render(world, camera);
  }

  function resize() {
    const w = host.clientWidth || 1, h = host.clientHeight || 1;
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    draw();
  }

  function decode(b64, Type) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Type(bytes.buffer);
  }

  function buildMeshes(scene) {
    if (group) {
      world.remove(group);
      group.traverse((o) => { if (o.geometry) { o.geometry.dispose(); o.material.dispose(); } });
    }
    group = new THREE.Group();
    meshes = scene.meshes.map((m, i) => {
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute("position", new THREE.BufferAttribute(decode(m.points, Float32Array), 3));
      geometry.setIndex(new THREE.BufferAttribute(decode(m.triangles, Uint32Array), 1));
      geometry.computeBoundingSphere();
      const owner = scene.owner[i];
      const material = new THREE.MeshStandardMaterial({
        color: new THREE.Color(colorOf(owner ? owner.label : "unknown")),
        flatShading: true, side: THREE.DoubleSide, roughness: 0.85, metalness: 0.0,
      });
      const mesh = new THREE.Mesh(geometry, material);
      mesh.userData.index = i;
      mesh.userData.enclosing = !!owner && ENCLOSING.has(owner.label) ? owner.label : null;
      group.add(mesh);
      return mesh;
    });
    world.add(group);
    const box = new THREE.Box3().setFromObject(group);
    const sphere = box.getBoundingSphere(new THREE.Sphere());
    const r = Math.max(sphere.radius, 1e-3);
    camera.near = r / 200;
    camera.far = r * 200;
    camera.position.copy(sphere.center).add(new THREE.Vector3(0.9 * r, -1.7 * r, 1.3 * r));
    camera.updateProjectionMatrix();
    controls.target.copy(sphere.center);
    controls.update();
    resize();
  }

  function light(set) {
    const architecture = $("show-architecture").checked;
    meshes.forEach((m, i) => {
      const selected = !!set && set.has(i);
      const faint = m.userData.enclosing && !architecture && !selected;
      const on = !faint && (!set || selected);
      m.visible = !(faint && m.userData.enclosing === "ceiling");
      m.material.transparent = !on;
      m.material.opacity = on ? 1 : faint ? 0.06 : 0.12;
      m.material.depthWrite = on;
      m.material.emissive.setHex(selected ? 0x3a3a3a : 0x000000);
    });
    draw();
  }

  // --- picking: a click (not a drag) on a mesh selects its object ---------------------
  const pointer = new THREE.Vector2();
  function hitAt(clientX, clientY) {
    const rect = renderer.domElement.getBoundingClientRect();
    pointer.set(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
    raycaster.setFromCamera(pointer, camera);
    const hits = raycaster.intersectObjects(meshes.filter((m) => m.visible && !m.material.transparent), false);
    return hits.length ? hits[0].object.userData.index : null;
  }
  if (renderer) {
    let down = null;
    renderer.domElement.addEventListener("pointerdown", (e) => { down = [e.clientX, e.clientY]; });
    renderer.domElement.addEventListener("pointerup", (e) => {
      if (!down || Math.hypot(e.clientX - down[0], e.clientY - down[1]) > 4) return;
      const i = hitAt(e.clientX, e.clientY);
      const scene = data.scenes[current];
      select(i === null ? null : scene.owner[i], i);
    });
  }

  // --- tree ----------------------------------------------------------------------------
  function treeItem(node) {
    const li = el("li");
    const row = el("div", "row");
    row.dataset.node = node.id;
    row.setAttribute("role", "treeitem");
    const twisty = el("span", "twisty", node.isObject ? "" : "▾");
    const sw = el("span", "swatch");
    sw.style.background = colorOf(node.label);
    const name = el("span", "name", node.label);
    row.append(twisty, sw, name);
    if (node.parsedAs) row.append(el("span", "was", "was " + node.parsedAs + " " + confText(node.confidence)));
    row.append(badge(written(node)));
    if (node.isObject) row.append(el("small", "count", node.meshes.length > 1 ? "×" + node.meshes.length : ""));
    row.addEventListener("click", () => select(node));
    twisty.addEventListener("click", (e) => {
      e.stopPropagation();
      li.classList.toggle("collapsed");
      twisty.textContent = li.classList.contains("collapsed") ? "▸" : "▾";
    });
    li.append(row);
    node.el = row;
    if (node.children.length) {
      const ul = el("ul", "tree");
      for (const c of node.children) ul.append(treeItem(c));
      li.append(ul);
    }
    return li;
  }

  // --- selection ---------------------------------------------------------------------
  let current = -1;
  let selected = null;

  function showScene(s) {
    current = s;
    root.dataset.scene = String(s);
    $("scene-select").value = String(s);
    const scene = data.scenes[s];
    const tree = $("tree");
    tree.textContent = "";
    for (const n of nodes) n.el = null;
    const ul = el("ul", "tree");
    ul.append(treeItem(scene.rootNode));
    tree.append(ul);
    const objects = nodes.filter((n) => n.scene === s && n.isObject).length;
    $("scene-stats").textContent = scene.meshes.length + " meshes, " + objects + " objects (" + scene.kind + ")";
    if (renderer) buildMeshes(scene);
  }

  function select(node, mesh) {
    if (node && node.scene !== current) showScene(node.scene);
    selected = node || null;
    root.dataset.selected = node ? String(node.id) : "";
    for (const row of document.querySelectorAll("#tree .row.selected")) row.classList.remove("selected");
    if (node && node.el) {
      for (let p = node.parent; p; p = p.parent) {
        const li = p.el.parentElement;
        li.classList.remove("collapsed");
        li.querySelector(".twisty").textContent = "▾";
      }
      node.el.classList.add("selected");
      node.el.scrollIntoView({ block: "nearest" });
    }
    const lit = node ? new Set(node.meshes) : null;
    root.dataset.highlighted = String(lit ? lit.size : 0);
    if (renderer) light(lit);
    showInfo(node, mesh);
  }

  function showInfo(node, mesh) {
    const info = $("info");
    info.textContent = "";
    if (!node) {
      info.append(el("p", "hint", "Drag to orbit, scroll to zoom, click a mesh or a node."));
      return;
    }
    const scene = data.scenes[node.scene];
    if (mesh !== undefined && mesh !== null) info.append(el("div", "mesh", "mesh " + scene.meshes[mesh].id));
    const ol = el("ol", "chain");
    for (const n of chain(node)) {
      const li = el("li", "", labelOf(n) + " ");
      li.append(badge(written(n)));
      ol.append(li);
    }
    info.append(ol);
    if (node.alternatives.length) {
      info.append(el("div", "alternatives",
        "alternatives: " + node.alternatives.map((a) => a.label + " " + a.p.toFixed(2)).join(", ")));
    }
    if (node.prim) info.append(el("div", "prim", node.prim));
  }

  // --- the collection's queue, least confident in the label written first --------------
  const sure = nodes.filter((n) => n.confidence !== null);
  sure.sort((a, b) => doubt(b) - doubt(a) || a.id - b.id);
  const queue = $("queue");
  for (const n of sure.slice(0, QUEUE_SHOWN)) {
    const li = el("li");
    li.dataset.node = n.id;
    li.dataset.doubt = doubt(n).toFixed(4);
    li.append(badge(written(n)), " " + labelOf(n));
    li.append(el("small", "", data.scenes[n.scene].name + " · " + chain(n).map((c) => c.label).join(" › ")));
    li.addEventListener("click", () => select(n));
    queue.append(li);
  }
  $("queue-note").textContent = sure.length
    ? (sure.length > QUEUE_SHOWN ? "the first " + QUEUE_SHOWN + " of " : "") + sure.length + " nodes with a confidence"
    : "no node carries a confidence (not a parse with confidences)";

  const picker = $("scene-select");
  data.scenes.forEach((scene, s) => picker.append(new Option(scene.name, String(s))));
  picker.addEventListener("change", () => { showScene(Number(picker.value)); select(null); });
  $("show-architecture").addEventListener("change", () => { if (renderer) light(selected ? new Set(selected.meshes) : null); });
  if (data.triangles.shown < data.triangles.source) {
    $("notice").textContent = "geometry simplified for display: " + data.triangles.shown + " of " +
      data.triangles.source + " triangles";
  }

  // --- for tests and scripts ---------------------------------------------------------
  window.scenegrammarReview = {
    nodes: () => nodes.map((n) => ({ id: n.id, scene: n.scene, label: n.label, meshes: n.meshes.length, doubt: n.confidence === null ? null : doubt(n) })),
    meshState: (mesh) => ({ visible: meshes[mesh].visible, opacity: meshes[mesh].material.opacity }),
    ownerOf: (mesh) => { const o = data.scenes[current].owner[mesh]; return o ? o.id : null; },
    // A point in client pixels where mesh `i` of the scene shown is the first hit, or null.
    pointOn(i) {
      if (!renderer || !meshes[i]) return null;
      const rect = renderer.domElement.getBoundingClientRect();
      const pos = meshes[i].geometry.getAttribute("position");
      const index = meshes[i].geometry.getIndex();
      const v = new THREE.Vector3(), c = new THREE.Vector3();
      for (let t = 0; t < index.count; t += 3) {
        c.set(0, 0, 0);
        for (let k = 0; k < 3; k++) c.add(v.fromBufferAttribute(pos, index.getX(t + k)));
        c.divideScalar(3).project(camera);
        const x = rect.left + ((c.x + 1) / 2) * rect.width, y = rect.top + ((1 - c.y) / 2) * rect.height;
        if (x > rect.left + 2 && x < rect.right - 2 && y > rect.top + 2 && y < rect.bottom - 2 && hitAt(x, y) === i) {
          return { x, y };
        }
      }
      return null;
    },
  };

  showScene(0);
  select(null);
})();
