// hairgen groom viewer: the strands of `groom.glb` as one THREE.LineSegments (one draw call)
// over the head mesh of the same file, orbited with OrbitControls.
//
// The GLB is hair-groom's line-set layout (crates/hair-groom/src/io/glb.rs): mesh "strands"
// (mode LINES, POSITION, optional COLOR_0, _STRAND_T, optional _GUIDE, _ORIGIN) and mesh "head"
// (TRIANGLES, POSITION, NORMAL). It is parsed here rather than with GLTFLoader: the custom
// attributes are read straight from the binary chunk, and the page needs nothing beyond three.js
// and OrbitControls.
//
// URL parameters:
//   view=NAME        the camera NAME of cameras.json (OpenCV intrinsics, exact: the canvas takes
//                    the camera's size and the projection its fx, fy, cx, cy)
//   az=, el=         orbit angles in degrees (az 0 looks at the face from +Z, el up); fov= (deg)
//   mask=1           hair flat white on black, unlit, aliased, no head and no panels: for
//                    silhouette checks
//   color=groom|t|origin|flat, guides=1, head=0: the panel's initial state
//   fps=1            after loading, time 120 frames of a turntable and show frames per second
//   src=URL          the GLB (default groom.glb)
// The page sets document.title to "ready" after its first frame (with " fps=N" after fps=1),
// or to "error: ..." when anything fails.

import * as THREE from 'three';
import { OrbitControls } from './vendor/OrbitControls.js';

const params = new URLSearchParams(location.search);
const mask = params.get('mask') === '1';
const hud = document.getElementById('hud');
const message = document.getElementById('message');

function fail(e) {
  const text = e && e.message ? e.message : String(e);
  document.title = 'error: ' + text;
  message.textContent = 'Cannot show the groom: ' + text;
  console.error('viewer: ' + text);
}
window.addEventListener('error', (ev) => fail(ev.error || ev.message));
window.addEventListener('unhandledrejection', (ev) => fail(ev.reason));

// Linear RGB colours (three.js works in linear sRGB and encodes the output).
const FLAT = [0.30, 0.18, 0.09];
const ROOT = [0.02, 0.08, 0.45];
const TIP = [1.0, 0.62, 0.02];
const ORIGIN_COLORS = [[0.05, 0.25, 0.75], [0.95, 0.35, 0.02], [0.05, 0.6, 0.1]];

const COMPONENTS = { 5121: Uint8Array, 5123: Uint16Array, 5125: Uint32Array, 5126: Float32Array };
const ITEMS = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4 };

async function fetchOk(url) {
  const res = await fetch(url);
  if (!res.ok) throw new Error(`${url}: HTTP ${res.status}`);
  return res;
}

/// Reads a GLB: its JSON and a function giving each accessor's elements.
function parseGlb(buffer) {
  const dv = new DataView(buffer);
  if (buffer.byteLength < 20 || dv.getUint32(0, true) !== 0x46546c67) {
    throw new Error('not a GLB file (no glTF magic)');
  }
  const jsonLength = dv.getUint32(12, true);
  const json = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 20, jsonLength)));
  const binStart = 20 + jsonLength + 8;
  // The accessor as a typed array with `stride` elements per vertex (item at offset 0).
  function accessor(index) {
    const a = json.accessors[index];
    const view = json.bufferViews[a.bufferView];
    const Type = COMPONENTS[a.componentType];
    if (!Type) throw new Error(`accessor ${index}: component type ${a.componentType}`);
    const itemSize = ITEMS[a.type];
    const start = binStart + (view.byteOffset || 0) + (a.byteOffset || 0);
    const stride = (view.byteStride || itemSize * Type.BYTES_PER_ELEMENT) / Type.BYTES_PER_ELEMENT;
    const length = (a.count - 1) * stride + itemSize;
    return { array: new Type(buffer, start, length), itemSize, stride, count: a.count,
             normalized: !!a.normalized, min: a.min, max: a.max };
  }
  return { json, accessor };
}

/// Every `stride`-th element of a strided accessor, packed.
function packed(acc) {
  if (acc.stride === acc.itemSize) return acc.array;
  const out = new acc.array.constructor(acc.count * acc.itemSize);
  for (let i = 0; i < acc.count; i++) {
    for (let k = 0; k < acc.itemSize; k++) out[i * acc.itemSize + k] = acc.array[i * acc.stride + k];
  }
  return out;
}

function meshNamed(glb, name) {
  const i = (glb.json.meshes || []).findIndex((m) => m.name === name);
  return i < 0 ? null : glb.json.meshes[i];
}

function loadStrands(glb) {
  const mesh = meshNamed(glb, 'strands');
  if (!mesh) throw new Error('the GLB has no "strands" mesh');
  const prim = mesh.primitives[0];
  const at = prim.attributes;
  const position = glb.accessor(at.POSITION);
  const index = glb.accessor(prim.indices);
  const n = position.count;
  const data = {
    position: position.array,
    index: index.array,
    min: position.min,
    max: position.max,
    points: n,
    strands: (mesh.extras && mesh.extras.strands) || 0,
    color: at.COLOR_0 !== undefined ? glb.accessor(at.COLOR_0) : null,
    t: at._STRAND_T !== undefined ? packed(glb.accessor(at._STRAND_T)) : null,
    guide: at._GUIDE !== undefined ? packed(glb.accessor(at._GUIDE)) : null,
    origin: at._ORIGIN !== undefined ? packed(glb.accessor(at._ORIGIN)) : null,
  };
  return data;
}

function loadHead(glb) {
  const mesh = meshNamed(glb, 'head');
  if (!mesh) return null;
  const prim = mesh.primitives[0];
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(glb.accessor(prim.attributes.POSITION).array, 3));
  if (prim.attributes.NORMAL !== undefined) {
    g.setAttribute('normal', new THREE.BufferAttribute(glb.accessor(prim.attributes.NORMAL).array, 3));
  } else {
    g.computeVertexNormals();
  }
  g.setIndex(new THREE.BufferAttribute(glb.accessor(prim.indices).array, 1));
  const material = new THREE.MeshStandardMaterial({ color: 0x9a9a9a, roughness: 0.85, metalness: 0 });
  return new THREE.Mesh(g, material);
}

/// Fills the display colour (u8 RGB per point) for a colour mode.
function fillColors(out, s, mode) {
  const n = s.points;
  const q = (v) => Math.max(0, Math.min(255, Math.round(v * 255)));
  if (mode === 'groom' && s.color) {
    const c = s.color;
    for (let i = 0; i < n; i++) {
      const j = i * c.stride;
      out[3 * i] = c.array[j]; out[3 * i + 1] = c.array[j + 1]; out[3 * i + 2] = c.array[j + 2];
    }
  } else if (mode === 't' && s.t) {
    const lut = new Uint8Array(256 * 3);
    for (let k = 0; k < 256; k++) {
      for (let c = 0; c < 3; c++) lut[3 * k + c] = q(ROOT[c] + (TIP[c] - ROOT[c]) * (k / 255));
    }
    for (let i = 0; i < n; i++) {
      const k = 3 * Math.round(s.t[i] * 255);
      out[3 * i] = lut[k]; out[3 * i + 1] = lut[k + 1]; out[3 * i + 2] = lut[k + 2];
    }
  } else if (mode === 'origin' && s.origin) {
    for (let i = 0; i < n; i++) {
      const c = ORIGIN_COLORS[s.origin[i]] || FLAT;
      out[3 * i] = q(c[0]); out[3 * i + 1] = q(c[1]); out[3 * i + 2] = q(c[2]);
    }
  } else {
    const c = FLAT;
    for (let i = 0; i < n; i++) {
      out[3 * i] = q(c[0]); out[3 * i + 1] = q(c[1]); out[3 * i + 2] = q(c[2]);
    }
  }
}

/// The segments of guide strands only.
function guideIndex(s) {
  let count = 0;
  for (let k = 0; k < s.index.length; k += 2) if (s.guide[s.index[k]]) count += 2;
  const out = new Uint32Array(count);
  let j = 0;
  for (let k = 0; k < s.index.length; k += 2) {
    if (s.guide[s.index[k]]) { out[j++] = s.index[k]; out[j++] = s.index[k + 1]; }
  }
  return out;
}

/// Kajiya–Kay shading of the strands' colours (diffuse by the sine between tangent and light,
/// a soft specular band), light from the camera's upper right. Adds the per-point tangents
/// (sum of the adjacent segments) to `geometry`.
function hairMaterial(geometry, s) {
  const tangent = new Float32Array(3 * s.points);
  const p = s.position, idx = s.index;
  for (let k = 0; k < idx.length; k += 2) {
    const a = 3 * idx[k], b = 3 * idx[k + 1];
    for (let c = 0; c < 3; c++) {
      const d = p[b + c] - p[a + c];
      tangent[a + c] += d; tangent[b + c] += d;
    }
  }
  geometry.setAttribute('hairTangent', new THREE.BufferAttribute(tangent, 3));
  return new THREE.ShaderMaterial({
    uniforms: { lightDir: { value: new THREE.Vector3(0.35, 0.6, 0.7).normalize() } },
    vertexShader: `
      attribute vec3 color;
      attribute vec3 hairTangent;
      varying vec3 vColor;
      varying vec3 vTangent;
      varying vec3 vView;
      void main() {
        vColor = color;
        vec4 mv = modelViewMatrix * vec4(position, 1.0);
        vTangent = normalMatrix * hairTangent;
        vView = -mv.xyz;
        gl_Position = projectionMatrix * mv;
      }`,
    fragmentShader: `
      uniform vec3 lightDir;
      varying vec3 vColor;
      varying vec3 vTangent;
      varying vec3 vView;
      void main() {
        vec3 t = normalize(vTangent);
        vec3 v = normalize(vView);
        float tl = dot(t, lightDir), tv = dot(t, v);
        float sinTL = sqrt(max(0.0, 1.0 - tl * tl)), sinTV = sqrt(max(0.0, 1.0 - tv * tv));
        float spec = pow(max(0.0, sinTL * sinTV - tl * tv), 40.0);
        gl_FragColor = vec4(vColor * (0.3 + 0.8 * sinTL) + vec3(0.12 * spec), 1.0);
        #include <colorspace_fragment>
      }`,
  });
}

/// A camera of cameras.json (OpenCV: x right, y down, z forward) as a three.js camera.
function opencvCamera(v, near, far) {
  const cam = new THREE.PerspectiveCamera();
  const W = v.width, H = v.height;
  const P = new THREE.Matrix4().set(
    2 * v.fx / W, 0, 1 - 2 * v.cx / W, 0,
    0, 2 * v.fy / H, 2 * v.cy / H - 1, 0,
    0, 0, -(far + near) / (far - near), -2 * far * near / (far - near),
    0, 0, -1, 0);
  cam.projectionMatrix.copy(P);
  cam.projectionMatrixInverse.copy(P).invert();
  const m = v.world_from_camera;
  const worldFromCv = new THREE.Matrix4().set(
    m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7],
    m[8], m[9], m[10], m[11], m[12], m[13], m[14], m[15]);
  const flip = new THREE.Matrix4().makeScale(1, -1, -1);
  worldFromCv.multiply(flip).decompose(cam.position, cam.quaternion, cam.scale);
  // Keep the intrinsics: three.js must not rebuild the projection from fov/aspect.
  cam.updateProjectionMatrix = () => {};
  return cam;
}

async function main() {
  const src = params.get('src') || 'groom.glb';
  const glb = parseGlb(await (await fetchOk(src)).arrayBuffer());
  const s = loadStrands(glb);

  const scene = new THREE.Scene();
  scene.background = new THREE.Color(mask ? 0x000000 : 0x202226);
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.BufferAttribute(s.position, 3));
  const colors = new Uint8Array(3 * s.points);
  const colorAttr = new THREE.BufferAttribute(colors, 3, true);
  geometry.setAttribute('color', colorAttr);
  const allIndex = new THREE.BufferAttribute(s.index, 1);
  geometry.setIndex(allIndex);
  geometry.boundingBox = new THREE.Box3(new THREE.Vector3(...s.min), new THREE.Vector3(...s.max));
  geometry.boundingSphere = geometry.boundingBox.getBoundingSphere(new THREE.Sphere());
  const material = mask ? new THREE.LineBasicMaterial({ color: 0xffffff }) : hairMaterial(geometry, s);
  const lines = new THREE.LineSegments(geometry, material);
  scene.add(lines);

  const head = mask ? null : loadHead(glb);
  if (head) scene.add(head);

  // Frame the hair (the bust below it may reach the shoulders).
  const center = geometry.boundingBox.getCenter(new THREE.Vector3());
  const radius = geometry.boundingSphere.radius;

  const near = 1e-3, far = 100;
  let camera;
  const viewName = params.get('view');
  let width = window.innerWidth, height = window.innerHeight;
  if (viewName) {
    const cams = await (await fetchOk('cameras.json')).json();
    const v = (cams.views || []).find((c) => c.name === viewName);
    if (!v) {
      throw new Error(`no view "${viewName}" in cameras.json (it has: ${(cams.views || []).map((c) => c.name).join(', ')})`);
    }
    camera = opencvCamera(v, near, far);
    width = v.width; height = v.height;
  } else {
    const fov = Number(params.get('fov') || 30);
    camera = new THREE.PerspectiveCamera(fov, width / height, near, far);
    const az = THREE.MathUtils.degToRad(Number(params.get('az') || 25));
    const el = THREE.MathUtils.degToRad(Number(params.get('el') || 10));
    const dist = Number(params.get('dist') || (1.6 * radius / Math.sin(THREE.MathUtils.degToRad(fov) / 2)));
    camera.position.set(
      center.x + dist * Math.cos(el) * Math.sin(az),
      center.y + dist * Math.sin(el),
      center.z + dist * Math.cos(el) * Math.cos(az));
    camera.lookAt(center);
  }
  scene.add(camera);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 1.2));
  const key = new THREE.DirectionalLight(0xffffff, 2.0);
  key.position.set(0.4, 0.6, 1.0);
  camera.add(key);

  const renderer = new THREE.WebGLRenderer({ antialias: !mask, preserveDrawingBuffer: true });
  renderer.setPixelRatio(mask || viewName ? 1 : window.devicePixelRatio);
  renderer.setSize(width, height);
  document.body.appendChild(renderer.domElement);

  // OrbitControls' constructor turns the camera toward its (still default) target: keep the
  // pose set above, then aim the controls.
  const pose = [camera.position.clone(), camera.quaternion.clone()];
  const controls = new OrbitControls(camera, renderer.domElement);
  camera.position.copy(pose[0]);
  camera.quaternion.copy(pose[1]);
  controls.target.copy(viewName
    ? camera.position.clone().add(new THREE.Vector3(0, 0, -1).applyQuaternion(camera.quaternion)
        .multiplyScalar(camera.position.distanceTo(center)))
    : center);
  // An orbit camera already looks at the target; a cameras.json camera keeps its exact rotation
  // until the user moves it.
  if (!viewName) controls.update();
  const render = () => renderer.render(scene, camera);
  controls.addEventListener('change', render);
  window.addEventListener('resize', () => {
    if (viewName) return;
    camera.aspect = window.innerWidth / window.innerHeight;
    camera.updateProjectionMatrix();
    renderer.setSize(window.innerWidth, window.innerHeight);
    render();
  });

  // Panel.
  let mode = params.get('color') || (s.color ? 'groom' : 'flat');
  const radios = document.querySelectorAll('input[name=color]');
  const available = { groom: !!s.color, t: !!s.t, origin: !!s.origin, flat: true };
  radios.forEach((r) => {
    r.disabled = !available[r.value];
    if (r.disabled) r.parentElement.classList.add('off');
    r.checked = r.value === mode;
    r.addEventListener('change', () => { mode = r.value; recolor(); render(); });
  });
  function recolor() {
    fillColors(colors, s, mode);
    colorAttr.needsUpdate = true;
  }
  recolor();
  const guides = document.getElementById('guides');
  let guideAttr = null;
  if (!s.guide) { guides.disabled = true; guides.parentElement.classList.add('off'); }
  guides.checked = params.get('guides') === '1' && !!s.guide;
  function setGuides() {
    if (guides.checked && !guideAttr) guideAttr = new THREE.BufferAttribute(guideIndex(s), 1);
    geometry.setIndex(guides.checked ? guideAttr : allIndex);
    updateHud();
  }
  guides.addEventListener('change', () => { setGuides(); render(); });
  const headBox = document.getElementById('head');
  if (!head) { headBox.disabled = true; headBox.parentElement.classList.add('off'); }
  headBox.checked = params.get('head') !== '0' && !!head;
  const setHead = () => { if (head) head.visible = headBox.checked; };
  headBox.addEventListener('change', () => { setHead(); render(); });
  setHead();

  let fpsText = '';
  function updateHud() {
    const segs = geometry.index.count / 2;
    hud.textContent = `${s.strands.toLocaleString('en')} strands · ${s.points.toLocaleString('en')} points · ` +
      `${segs.toLocaleString('en')} segments drawn${fpsText}`;
  }
  setGuides();
  if (mask) {
    document.getElementById('panel').classList.add('hidden');
    hud.classList.add('hidden');
  }

  render();
  requestAnimationFrame(() => {
    if (params.get('fps') === '1') {
      // A turntable of 120 frames drawn back to back; reading a pixel after each waits for the
      // GPU, so the time is what drawing takes, not the display's refresh.
      const frames = 120;
      const gl = renderer.getContext();
      const pixel = new Uint8Array(4);
      const t0 = performance.now();
      for (let k = 0; k < frames; k++) {
        scene.rotation.y = (2 * Math.PI * k) / frames;
        render();
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
      }
      const fps = frames / ((performance.now() - t0) / 1000);
      scene.rotation.y = 0;
      render();
      fpsText = ` · ${fps.toFixed(1)} fps`;
      updateHud();
      document.title = `ready fps=${fps.toFixed(1)}`;
      return;
    }
    document.title = 'ready';
  });
}

main().catch(fail);
