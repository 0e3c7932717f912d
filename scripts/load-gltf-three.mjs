// Loads a .glb with three.js (GLTFLoader + MeshoptDecoder, from .tools/node_modules/three) in
// Node and prints what it decoded as JSON: triangles, vertices, the world-space box (node
// transforms applied), whether every normal is unit length (within 2%), the vertex colour range.
// Usage: node scripts/load-gltf-three.mjs FILE.glb
import fs from 'fs';
import path from 'path';
import { fileURLToPath, pathToFileURL } from 'url';

const here = path.dirname(fileURLToPath(import.meta.url));
const three = path.join(here, '..', '.tools', 'node_modules', 'three');
const THREE = await import(pathToFileURL(path.join(three, 'build', 'three.module.js')).href);
const { GLTFLoader } = await import(pathToFileURL(path.join(three, 'examples', 'jsm', 'loaders', 'GLTFLoader.js')).href);
const { MeshoptDecoder } = await import(pathToFileURL(path.join(three, 'examples', 'jsm', 'libs', 'meshopt_decoder.module.js')).href);

const bytes = fs.readFileSync(process.argv[2]);
const data = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
const loader = new GLTFLoader();
loader.setMeshoptDecoder(MeshoptDecoder);
loader.parse(data, '', (gltf) => {
  gltf.scene.updateMatrixWorld(true);
  let triangles = 0;
  const vertices = new Set();
  const box = new THREE.Box3();
  let normalsUnit = true, normals = 0;
  let colorMin = [Infinity, Infinity, Infinity], colorMax = [-Infinity, -Infinity, -Infinity], colors = 0;
  const v = new THREE.Vector3();
  gltf.scene.traverse((o) => {
    if (!o.isMesh) return;
    const g = o.geometry;
    triangles += (g.index ? g.index.count : g.attributes.position.count) / 3;
    if (!vertices.has(g.attributes.position)) {
      vertices.add(g.attributes.position);
      const p = g.attributes.position;
      for (let i = 0; i < p.count; ++i) box.expandByPoint(v.fromBufferAttribute(p, i).applyMatrix4(o.matrixWorld));
      const n = g.attributes.normal;
      if (n) for (let i = 0; i < n.count; ++i, ++normals) {
        const l = v.fromBufferAttribute(n, i).length();
        if (Math.abs(l - 1) > 0.02) normalsUnit = false;
      }
      const c = g.attributes.color;
      if (c) for (let i = 0; i < c.count; ++i, ++colors) for (let k = 0; k < 3; ++k) {
        const x = c.getComponent(i, k);
        colorMin[k] = Math.min(colorMin[k], x);
        colorMax[k] = Math.max(colorMax[k], x);
      }
    }
  });
  let vertexCount = 0;
  for (const p of vertices) vertexCount += p.count;
  console.log(JSON.stringify({ triangles, vertices: vertexCount, min: box.min.toArray(), max: box.max.toArray(),
                               normals, normals_unit: normalsUnit, colors,
                               color_min: colors ? colorMin : null, color_max: colors ? colorMax : null }));
}, (err) => { console.error(String(err && err.message || err)); process.exit(1); });
