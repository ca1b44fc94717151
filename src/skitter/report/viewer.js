// The report page's 3D player: bundled with three.js by `make setup` (esbuild) into
// build/viewer.bundle.js, which report.html inlines. Exposes window.skitterPlayer.
import * as THREE from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";

function skitterPlayer(canvas, glbBase64, ui, follow) {
  const bytes = Uint8Array.from(atob(glbBase64), (c) => c.charCodeAt(0));
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xdfe6ee);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.0));
  const sun = new THREE.DirectionalLight(0xffffff, 1.5);
  sun.position.set(1, 3, 2);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 200);
  const controls = new OrbitControls(camera, canvas);
  let mixer = null, clip = null, playing = true, target = null, last = null;
  const resize = () => {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  };
  const show = (t) => {
    mixer.setTime(t);
    ui.time.textContent = t.toFixed(2) + " s";
    ui.scrub.value = String(t);
  };
  new GLTFLoader().parse(bytes.buffer, "", (gltf) => {
    scene.add(gltf.scene);
    clip = gltf.animations[0];
    mixer = new THREE.AnimationMixer(gltf.scene);
    mixer.clipAction(clip).play();
    ui.scrub.max = String(clip.duration);
    target = gltf.scene.getObjectByName(follow) || gltf.scene;
    mixer.setTime(0);
    gltf.scene.updateMatrixWorld(true);
    const p = target.getWorldPosition(new THREE.Vector3());
    camera.position.set(p.x + 0.45, p.y + 0.35, p.z + 0.55);
    controls.target.copy(p);
    controls.update();
    last = performance.now();
    resize();
    requestAnimationFrame(frame);
  }, (err) => console.error(err));
  function frame(now) {
    const dt = (now - last) / 1000;
    last = now;
    if (playing && mixer) {
      const t = (mixer.time + dt) % clip.duration;
      show(t);
    }
    if (target) {  // the camera keeps its offset to the creature
      const p = target.getWorldPosition(new THREE.Vector3());
      const move = p.clone().sub(controls.target);
      controls.target.add(move);
      camera.position.add(move);
    }
    controls.update();
    renderer.render(scene, camera);
    requestAnimationFrame(frame);
  }
  ui.play.addEventListener("click", () => {
    playing = !playing;
    ui.play.textContent = playing ? "Pause" : "Play";
  });
  ui.scrub.addEventListener("input", () => {
    playing = false;
    ui.play.textContent = "Play";
    if (mixer) show(Number(ui.scrub.value));
  });
  window.addEventListener("resize", resize);
}

window.skitterPlayer = skitterPlayer;
