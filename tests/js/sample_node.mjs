// Load a .glb with three.js's GLTFLoader (no DOM) and sample a node's world position.
// Usage: node sample_node.mjs FILE NODE T1 T2 ...; prints JSON {duration, positions}.
import { readFile } from "node:fs/promises";
import * as THREE from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";

const [file, name, ...times] = process.argv.slice(2);
const data = await readFile(file);
const buffer = data.buffer.slice(data.byteOffset, data.byteOffset + data.byteLength);
const gltf = await new Promise((resolve, reject) =>
  new GLTFLoader().parse(buffer, "", resolve, reject));
const clip = gltf.animations[0];
const mixer = new THREE.AnimationMixer(gltf.scene);
// Played once and held at its end: a time at the clip's end is its last pose, not its first.
const action = mixer.clipAction(clip);
action.setLoop(THREE.LoopOnce, 1);
action.clampWhenFinished = true;
action.play();
const node = gltf.scene.getObjectByName(name);
if (!node) throw new Error(`no node ${name}`);
const positions = times.map((t) => {
  mixer.setTime(Number(t));
  gltf.scene.updateMatrixWorld(true);
  return node.getWorldPosition(new THREE.Vector3()).toArray();
});
console.log(JSON.stringify({ duration: clip.duration, positions, nodes: gltf.scene.children.length }));
