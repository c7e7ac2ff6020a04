// What the review page uses of three.js, bundled by scripts/vendor-three into one IIFE
// that defines the global THREE: tree-shaking keeps the page small (about 0.55 MB).
export {
  BufferAttribute, BufferGeometry, Box3, Color, DirectionalLight, DoubleSide, Group,
  HemisphereLight, Mesh, MeshStandardMaterial, PerspectiveCamera, Raycaster, Scene, Sphere,
  Vector2, Vector3, WebGLRenderer,
} from 'three';
export { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
