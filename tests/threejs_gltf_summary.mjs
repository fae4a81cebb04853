// Open GLB files with three.js's GLTFLoader in Node and print one JSON summary per file:
// node threejs_gltf_summary.mjs NODE_MODULES_DIR FILE...
// (bones of each skinned mesh, animations with their durations and track counts, the
// number of triangles, and the morph-target tracks our float curves become).
import fs from "fs";
import path from "path";
import { pathToFileURL } from "url";

const [modulesDir, ...files] = process.argv.slice(2);
const mods = path.resolve(modulesDir);
const THREE = await import(pathToFileURL(path.join(mods, "three/build/three.module.js")).href);
const { GLTFLoader } = await import(pathToFileURL(path.join(mods, "three/examples/jsm/loaders/GLTFLoader.js")).href);

for (const file of files) {
  const buf = fs.readFileSync(path.resolve(file));
  const data = buf.buffer.slice(buf.byteOffset, buf.byteOffset + buf.byteLength);
  const gltf = await new Promise((resolve, reject) => new GLTFLoader().parse(data, "", resolve, reject));
  const skinned = [];
  let triangles = 0;
  gltf.scene.traverse((o) => {
    if (o.isSkinnedMesh) {
      skinned.push({ name: o.name, bones: o.skeleton.bones.map((b) => b.name) });
    }
    if (o.isMesh && o.geometry.index && !o.isPoints) {
      if (o.geometry.index.count % 3 === 0 && o.isSkinnedMesh) triangles += o.geometry.index.count / 3;
    }
  });
  // play each clip for a moment to see that three.js can evaluate it
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const probe = ["LeftFoot", "RightFoot", "RightHand", "Head"];
  const animations = gltf.animations.map((a) => {
    const action = mixer.clipAction(a);
    action.play();
    mixer.setTime(a.duration * 0.37);
    gltf.scene.updateMatrixWorld(true);
    const at = {};
    for (const name of probe) {
      const o = gltf.scene.getObjectByName(name);
      if (o) at[name] = new THREE.Vector3().setFromMatrixPosition(o.matrixWorld).toArray();
    }
    action.stop();
    return {
      name: a.name,
      duration: a.duration,
      tracks: a.tracks.length,
      morphTracks: a.tracks.filter((t) => t.name.endsWith(".morphTargetInfluences")).map((t) => t.name),
      cubic: a.tracks.every((t) => t.createInterpolant.isInterpolantFactoryMethodGLTFCubicSpline === true),
      probeTime: a.duration * 0.37,
      probe: at,
    };
  });
  console.log(JSON.stringify({ file: path.basename(file), skinned, triangles, animations }));
}
