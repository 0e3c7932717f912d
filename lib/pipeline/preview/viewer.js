// The browser preview's script (sdfkit view, sdfkit mesh --preview): bundled with three.js at
// build time (esbuild from .tools/, lib/CMakeLists.txt), inlined into the HTML file that
// pipeline/preview.cpp writes. Reads the model (base64 GLB) and the report (JSON) from the page's
// <script type="application/octet-stream|json"> elements; no network.
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { RoomEnvironment } from 'three/examples/jsm/environments/RoomEnvironment.js';
import { MeshoptDecoder } from 'three/examples/jsm/libs/meshopt_decoder.module.js';

const status = document.getElementById('status');
function fail(message) {
  status.textContent = 'error: ' + message;
  console.error('sdfkit preview: ' + message);
  window.sdfkitPreview = { ready: true, error: message };
}

function base64Bytes(text) {
  const bin = atob(text.replace(/\s+/g, ''));
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; ++i) out[i] = bin.charCodeAt(i);
  return out;
}

function showReport(report) {
  const table = document.getElementById('report');
  for (const [key, value] of Object.entries(report)) {
    const row = table.insertRow();
    row.insertCell().textContent = key;
    row.insertCell().textContent = typeof value === 'object' ? JSON.stringify(value) : String(value);
  }
}

async function main() {
  const report = JSON.parse(document.getElementById('sdfkit-report').textContent);
  showReport(report);
  const bytes = base64Bytes(document.getElementById('sdfkit-model').textContent);
  const canvas = document.getElementById('view');
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x20242b);
  const pmrem = new THREE.PMREMGenerator(renderer);
  scene.environment = pmrem.fromScene(new RoomEnvironment(), 0.04).texture;
  scene.environmentIntensity = 0.7;
  const sun = new THREE.DirectionalLight(0xffffff, 1.2);
  sun.position.set(1, 2, 1.5);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(40, 1, 1e-3, 1e6);
  const controls = new OrbitControls(camera, canvas);
  controls.enableDamping = true;

  await MeshoptDecoder.ready;
  const loader = new GLTFLoader();
  loader.setMeshoptDecoder(MeshoptDecoder);
  const gltf = await loader.parseAsync(bytes.buffer, '');
  scene.add(gltf.scene);
  const meshes = [];
  gltf.scene.traverse((o) => { if (o.isMesh) meshes.push(o); });
  if (meshes.length === 0) throw new Error('the model has no triangles');

  // Frame the model: look at its box from the front, slightly above.
  gltf.scene.updateMatrixWorld(true);
  const box = new THREE.Box3().setFromObject(gltf.scene);
  const centre = box.getCenter(new THREE.Vector3());
  const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 1e-6);
  const distance = radius / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2)) * 1.1;
  camera.position.copy(centre).add(new THREE.Vector3(0.55, 0.45, 1).normalize().multiplyScalar(distance));
  camera.near = distance / 1000;
  camera.far = distance * 10;
  controls.target.copy(centre);
  controls.update();

  const wire = document.getElementById('wireframe');
  wire.addEventListener('change', () => {
    for (const m of meshes) for (const mat of [].concat(m.material)) mat.wireframe = wire.checked;
  });

  function resize() {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) || canvas.height !== Math.floor(h * renderer.getPixelRatio())) {
      renderer.setSize(w, h, false);
      camera.aspect = w / Math.max(h, 1);
      camera.updateProjectionMatrix();
    }
  }
  let frames = 0;
  renderer.setAnimationLoop(() => {
    resize();
    controls.update();
    renderer.render(scene, camera);
    if (++frames === 2) {
      status.textContent = '';
      window.sdfkitPreview = { ready: true, error: null, meshes: meshes.length };
    }
  });
}

main().catch((e) => fail(e && e.message ? e.message : String(e)));
