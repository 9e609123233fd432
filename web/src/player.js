// The 3D player: markers (original and repaired) and the solved skeleton, three.js + OrbitControls.
// The lab is Z-up; the camera's up vector follows. Renders only when something changed.
import {
  Scene, PerspectiveCamera, WebGLRenderer, InstancedMesh, SphereGeometry, MeshLambertMaterial, HemisphereLight,
  DirectionalLight, Color, Object3D, Vector3, Vector2, Raycaster, GridHelper, LineSegments, BufferGeometry,
  BufferAttribute, LineBasicMaterial, DynamicDrawUsage,
} from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { COLORS, stateColor } from './colors.js';
import { STATE } from './data.js';

export class Player {
  constructor(container, report, onHover) {
    this.report = report;
    this.container = container;
    this.frame = 0;
    this.mode = report.meta.repaired ? 'both' : 'original';
    this.showSkeleton = true;
    this.selected = -1;
    this.needsRender = true;

    const nm = report.nm;
    this.renderer = new WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    container.appendChild(this.renderer.domElement);
    this.scene = new Scene();
    this.scene.background = new Color('#15161a');
    this.camera = new PerspectiveCamera(45, 1, 0.01, 500);
    this.camera.up.set(0, 0, 1);
    this.scene.add(new HemisphereLight('#ffffff', '#444455', 2.2));
    const sun = new DirectionalLight('#ffffff', 1.2);
    sun.position.set(3, -4, 8);
    this.scene.add(sun);

    // Extent of the data: centre, size and floor height.
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (const mk of report.markers) {
      const p = mk.original;
      for (let f = 0; f < report.nf; f += Math.max(1, Math.floor(report.nf / 400))) {
        if (!mk.valid[f]) continue;
        for (let a = 0; a < 3; a++) {
          lo[a] = Math.min(lo[a], p[3 * f + a]);
          hi[a] = Math.max(hi[a], p[3 * f + a]);
        }
      }
    }
    if (!isFinite(lo[0])) lo.fill(-1), hi.fill(1);
    this.center = new Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
    const size = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 0.5);
    const floor = Math.min(lo[2], 0);
    const grid = new GridHelper(Math.ceil(size * 1.5 + 2), Math.ceil(size * 1.5 + 2), '#3a3f4a', '#2a2e36');
    grid.rotation.x = Math.PI / 2;
    grid.position.set(this.center.x, this.center.y, floor);
    this.scene.add(grid);

    // Markers: the shown sample (repaired or original) and, in "both", a ghost at the original
    // position of samples the repair changed.
    const radius = Math.max(0.007, Math.min(0.02, size / 120));
    this.radius = radius;
    this.markers = new InstancedMesh(new SphereGeometry(radius, 12, 8), new MeshLambertMaterial(), nm);
    this.ghosts = new InstancedMesh(new SphereGeometry(radius * 0.75, 8, 6),
      new MeshLambertMaterial({ color: COLORS.bad, transparent: true, opacity: 0.55 }), nm);
    for (const mesh of [this.markers, this.ghosts]) {
      mesh.instanceMatrix.setUsage(DynamicDrawUsage);
      mesh.frustumCulled = false;
      this.scene.add(mesh);
    }
    this.markers.setColorAt(0, new Color('#ffffff'));

    // Bones: one segment per joint with a parent.
    this.bones = null;
    if (report.skeleton) {
      const s = report.skeleton;
      this.bonePairs = [];
      s.parents.forEach((p, j) => { if (p >= 0) this.bonePairs.push(p, j); });
      const geometry = new BufferGeometry();
      geometry.setAttribute('position', new BufferAttribute(new Float32Array(this.bonePairs.length * 3), 3)
        .setUsage(DynamicDrawUsage));
      this.bones = new LineSegments(geometry, new LineBasicMaterial({ color: '#f2c46d' }));
      this.bones.frustumCulled = false;
      this.scene.add(this.bones);
      this.joints = new InstancedMesh(new SphereGeometry(radius * 0.8, 8, 6),
        new MeshLambertMaterial({ color: '#f2c46d' }), s.names.length);
      this.joints.frustumCulled = false;
      this.scene.add(this.joints);
    }

    // Start close to the body at frame 0 (a walk crosses the whole volume: follow it).
    const body = Math.max(1.2, hi[2] - lo[2]);
    const spread = Math.max(hi[0] - lo[0], hi[1] - lo[1]);
    this.follow = spread > 2.5 * body;
    const start = this.centroid(0) || [this.center.x, this.center.y];
    const dist = 1.6 * body;
    this.camera.position.set(start[0] + dist * 0.55, start[1] - dist, this.center.z + dist * 0.35);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.set(start[0], start[1], this.center.z);
    this.controls.addEventListener('change', () => { this.needsRender = true; });
    this.controls.update();

    this.dummy = new Object3D();
    this.color = new Color();
    this.raycaster = new Raycaster();
    this.pointer = new Vector2();
    this.onHover = onHover;
    this.renderer.domElement.addEventListener('pointermove', (e) => this.hover(e));
    this.renderer.domElement.addEventListener('pointerleave', () => onHover(null));
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    this.setFrame(0);
    const loop = () => {
      if (this.needsRender) {
        this.needsRender = false;
        this.renderer.render(this.scene, this.camera);
        if (this.afterRender) this.afterRender();
      }
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  // Mean position of the markers shown at frame f (x, y), or null.
  centroid(f) {
    let x = 0, y = 0, n = 0;
    for (const mk of this.report.markers) {
      if (!mk.valid[f]) continue;
      x += mk.original[3 * f];
      y += mk.original[3 * f + 1];
      n++;
    }
    return n ? [x / n, y / n] : null;
  }

  resize() {
    const w = Math.max(50, this.container.clientWidth), h = Math.max(50, this.container.clientHeight);
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = `${w}px`;
    this.renderer.domElement.style.height = `${h}px`;
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.needsRender = true;
  }

  // The position shown for marker m at frame f, or null.
  shownPosition(mk, f) {
    const src = this.mode === 'original' || !mk.repaired ? mk.original : mk.repaired;
    const x = src[3 * f];
    return Number.isNaN(x) ? null : [x, src[3 * f + 1], src[3 * f + 2]];
  }

  setFrame(f) {
    const { report } = this;
    f = Math.max(0, Math.min(report.nf - 1, Math.round(f)));
    this.frame = f;
    const d = this.dummy;
    let cx = 0, cy = 0, cn = 0;
    for (const mk of report.markers) {
      const p = this.shownPosition(mk, f);
      if (p) {
        d.position.set(p[0], p[1], p[2]);
        d.scale.setScalar(mk.index === this.selected ? 1.6 : 1);
        cx += p[0]; cy += p[1]; cn++;
      } else {
        d.scale.setScalar(0);
      }
      d.updateMatrix();
      this.markers.setMatrixAt(mk.index, d.matrix);
      const s = mk.state[f];
      const shownState = this.mode === 'original' ? (s >= STATE.FILL ? STATE.MISSING : s) : s;
      this.color.set(shownState === STATE.VALID ? COLORS.validMarker : stateColor(report.reasons, shownState));
      if (mk.index === this.selected && shownState === STATE.VALID) this.color.set('#ffffff');
      this.markers.setColorAt(mk.index, this.color);
      // Ghost: the original sample where the repair moved or dropped it.
      const ghost = this.mode === 'both' && mk.repaired && mk.valid[f] && (mk.changed[f] || !mk.rvalid[f]);
      if (ghost) {
        d.position.set(mk.original[3 * f], mk.original[3 * f + 1], mk.original[3 * f + 2]);
        d.scale.setScalar(1);
      } else {
        d.scale.setScalar(0);
      }
      d.updateMatrix();
      this.ghosts.setMatrixAt(mk.index, d.matrix);
    }
    this.markers.instanceMatrix.needsUpdate = true;
    this.markers.instanceColor.needsUpdate = true;
    this.ghosts.instanceMatrix.needsUpdate = true;
    this.markers.computeBoundingSphere();

    if (this.bones) {
      const s = report.skeleton, nj = s.names.length;
      const sf = Math.min(f, s.frames - 1);
      const visible = this.showSkeleton && sf >= 0;
      this.bones.visible = visible;
      this.joints.visible = visible;
      if (visible) {
        const attr = this.bones.geometry.getAttribute('position');
        for (let i = 0; i < this.bonePairs.length; i++) {
          const o = (sf * nj + this.bonePairs[i]) * 3;
          attr.setXYZ(i, s.positions[o], s.positions[o + 1], s.positions[o + 2]);
        }
        attr.needsUpdate = true;
        for (let j = 0; j < nj; j++) {
          const o = (sf * nj + j) * 3;
          d.position.set(s.positions[o], s.positions[o + 1], s.positions[o + 2]);
          d.scale.setScalar(s.names[j].endsWith('.end') ? 0 : 1);
          d.updateMatrix();
          this.joints.setMatrixAt(j, d.matrix);
        }
        this.joints.instanceMatrix.needsUpdate = true;
      }
    }
    // Follow: the camera moves with the markers' centroid (walking takes leave the view otherwise).
    if (this.follow && cn > 0) {
      const dx = cx / cn - this.controls.target.x, dy = cy / cn - this.controls.target.y;
      this.controls.target.x += dx; this.controls.target.y += dy;
      this.camera.position.x += dx; this.camera.position.y += dy;
      this.controls.update();
    }
    this.needsRender = true;
  }

  hover(event) {
    const rect = this.renderer.domElement.getBoundingClientRect();
    this.pointer.set(((event.clientX - rect.left) / rect.width) * 2 - 1, -((event.clientY - rect.top) / rect.height) * 2 + 1);
    this.raycaster.setFromCamera(this.pointer, this.camera);
    const hits = this.raycaster.intersectObject(this.markers, false);
    const hit = hits.find((h) => this.shownPosition(this.report.markers[h.instanceId], this.frame));
    this.onHover(hit ? { marker: hit.instanceId, x: event.clientX - rect.left, y: event.clientY - rect.top } : null);
  }

  // Screen position (pixels in the view) of a lab point, or null when behind the camera.
  project(p) {
    const v = new Vector3(p[0], p[1], p[2]).project(this.camera);
    if (v.z > 1) return null;
    return { x: ((v.x + 1) / 2) * this.container.clientWidth, y: ((1 - v.y) / 2) * this.container.clientHeight };
  }

  // Centres the orbit on marker m at the current frame.
  focus(m) {
    const p = this.shownPosition(this.report.markers[m], this.frame);
    if (!p) return;
    const delta = new Vector3(p[0], p[1], p[2]).sub(this.controls.target);
    this.controls.target.add(delta);
    this.camera.position.add(delta);
    this.controls.update();
    this.needsRender = true;
  }
}
