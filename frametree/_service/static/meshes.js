// Frames' mesh files in the viewer. A snapshot's shape {shape: "mesh", file, scale, ...} is
// fetched from GET /viewer/meshes/{frame}/{k} (k: its place in the frame's geometry; with the
// token, as every read) and read by three.js's own loaders (vendored): STL, OBJ, Collada
// (.dae, in its own unit and coordinates as written: z up, as in the tree) and glTF/GLB (a
// glTF's `file.glb#meshes/3` is that mesh of the file; a whole file its scene). Each is drawn
// in the colour its shape gives (rgba), else in the file's own materials (an STL's: grey);
// a collision one as an orange wire frame; front faces only, as RViz draws them (a mirroring
// scale turns them, as three.js does). Its matrix is its frame's pose in the fixed frame
// times its origin times its scale, set by placeMeshes whenever the poses change. One file is
// fetched and read once per page (its copies share the geometry; one that failed is tried
// again with the next snapshot). A mesh that cannot be read is logged to the console and
// counted (meshCounts), and the rest are drawn.

import * as THREE from "three";
import { ColladaLoader } from "three/addons/loaders/ColladaLoader.js";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { OBJLoader } from "three/addons/loaders/OBJLoader.js";
import { STLLoader } from "three/addons/loaders/STLLoader.js";

import { COLLISION, NO_COLOR } from "./shapes.js";
import { authHeaders } from "./util.js";

const read = new Map();  // the URL and file -> a promise of the file's object (copied for each use)
const counts = { loading: 0, loaded: 0, failed: 0 };

/** How many meshes are being read, have been read, and could not be read. */
export const meshCounts = () => ({ ...counts });

const GREY = new THREE.MeshLambertMaterial({ color: new THREE.Color(...NO_COLOR.slice(0, 3)) });

/** The object a mesh file's bytes make (`file`: as the snapshot gives it, `#meshes/k` a part). */
async function parse(file, bytes) {
  const [path, part = ""] = file.split("#");
  const ext = path.slice(path.lastIndexOf(".") + 1).toLowerCase();
  if (ext === "stl") {
    const geometry = new STLLoader().parse(bytes);
    geometry.computeVertexNormals();  // (its faces': an STL's own normals are often zero)
    return new THREE.Mesh(geometry, GREY);
  }
  if (ext === "obj") return new OBJLoader().parse(new TextDecoder().decode(bytes));
  if (ext === "dae") {
    const { scene } = new ColladaLoader().parse(new TextDecoder().decode(bytes), "");
    scene.rotation.set(0, 0, 0);  // (its loader turns a z-up file to three.js's y up; the tree is z up)
    return scene;
  }
  if (ext === "glb" || ext === "gltf") {
    const gltf = await new GLTFLoader().parseAsync(bytes, "");
    const mesh = /^meshes\/(\d+)$/.exec(part);
    if (!mesh) return gltf.scene;
    const object = (await gltf.parser.getDependency("mesh", Number(mesh[1]))).clone();
    object.matrix.identity().decompose(object.position, object.quaternion, object.scale);  // (a node's pose, set on it)
    return object;
  }
  throw new Error(`expected an STL, OBJ, DAE, glTF or GLB file, got ${path}`);
}

async function fetchAndParse(url, file) {
  const resp = await fetch(url, { headers: authHeaders(), cache: "no-store" });
  if (!resp.ok) throw new Error(`GET ${url}: ${resp.status} ${(await resp.text()).slice(0, 300)}`);
  const object = await parse(file, await resp.arrayBuffer());
  object.traverse((o) => {
    if (o.isMesh && !o.geometry.getAttribute("normal")) o.geometry.computeVertexNormals();  // (none in the file)
  });
  return object;
}

/** The material of shape `s`'s mesh: its colour's (to dispose of with it), a collision's wire
 * frame, or null (the file's own). */
function material(s) {
  if (s.role !== "visual") return COLLISION;
  if (!s.rgba) return null;
  const [r, g, b, a] = s.rgba;
  return new THREE.MeshLambertMaterial({ color: new THREE.Color(r, g, b), transparent: a < 1, opacity: a });
}

/** Fill `group` with a holder for each mesh of `shapes` (frame name -> list of shapes), each
 * filled with its file's object once read; `loaded()` is called then (to draw it). */
export function buildMeshes(group, shapes, loaded) {
  for (const { userData: { material } } of group.children) {
    if (material && material !== COLLISION) material.dispose();
  }
  group.clear();
  for (const [frame, list] of shapes) {
    list.forEach((s, k) => {
      if (s.shape !== "mesh") return;
      const [w, x, y, z] = s.rotation;
      const holder = new THREE.Group();
      holder.matrixAutoUpdate = false;
      holder.visible = false;
      holder.userData = { frame, k, role: s.role, file: s.file, status: "loading", rgba: s.rgba, material: material(s),
        local: new THREE.Matrix4().compose(new THREE.Vector3(...s.translation), new THREE.Quaternion(x, y, z, w),
          new THREE.Vector3(...s.scale)) };
      group.add(holder);
      const url = `viewer/meshes/${frame.split("/").map(encodeURIComponent).join("/")}/${k}`;
      const key = `${url} ${s.file}`;
      if (!read.has(key)) {
        counts.loading += 1;
        read.set(key, fetchAndParse(url, s.file).then(
          (object) => { counts.loading -= 1; counts.loaded += 1; return object; },
          (error) => {
            counts.loading -= 1; counts.failed += 1;
            read.delete(key);  // (tried again with the next snapshot)
            console.error(`frametree viewer: frame ${frame}: mesh ${s.file}: ${error.message || error}`);
            return null;
          }));
      }
      read.get(key).then((object) => {
        holder.userData.status = object ? "loaded" : "failed";
        if (object) {
          const copy = object.clone();  // (sharing its geometry and the file's materials)
          const own = holder.userData.material;
          if (own) copy.traverse((o) => { if (o.isMesh) o.material = own; });
          holder.add(copy);
        }
        loaded();
      });
    });
  }
}

/** Pose every mesh of `group` in its frame (`poseOf(frame)`: a Matrix4), shown when its frame
 * is drawn (`has(frame)`), its role is on in `show` and its file is read. */
export function placeMeshes(group, has, poseOf, show) {
  for (const holder of group.children) {
    const { frame, role, local, status } = holder.userData;
    holder.visible = status === "loaded" && show[role] && has(frame);
    if (holder.visible) {
      holder.matrix.multiplyMatrices(poseOf(frame), local);
      holder.matrixWorldNeedsUpdate = true;
    }
  }
}

/** Every mesh, for tests: {frame, index (its place in the frame's geometry), role, shape
 * "mesh", file, status (loading, loaded, failed), visible, color [r, g, b] | null (the file's
 * own, or a wire frame), matrix (16 numbers, column-major: its frame's pose in the fixed frame
 * times its origin and scale; null when hidden), box [[x, y, z] min, max] of its vertices in
 * the fixed frame (null when hidden)}. */
export function meshInfo(group) {
  return group.children.map((holder) => {
    const { frame, k, role, file, status, rgba } = holder.userData;
    const visible = holder.visible;
    let box = null;
    if (visible) {
      holder.updateMatrixWorld(true);
      const b = new THREE.Box3().setFromObject(holder, true);
      box = [b.min.toArray(), b.max.toArray()];
    }
    return { frame, index: k, role, shape: "mesh", file, status, visible,
      color: role === "visual" && rgba ? rgba.slice(0, 3) : null, matrix: visible ? holder.matrix.toArray() : null, box };
  });
}
