#!/usr/bin/env node
// Writes scenes/assets/bunny.obj from the npm registry's `bunny` package
// (1.0.1, "Public Domain": the Stanford 3D Scanning Repository's bunny, as
// packaged by Mikola Lysenko). Nobody here modelled it. Run:
//     cd /tmp && npm pack bunny && tar xzf bunny-1.0.1.tgz
//     node scenes/assets/make_bunny.js /tmp/package
// The package's positions and cells (0-based triangles) go into the OBJ
// unchanged but for a move and a scale: the bunny stands on y = 0, centred
// on x and z, 1.5 units tall. Normals are left to cubeflect (area-weighted).
const fs = require("fs");
const path = require("path");
const pkg = process.argv[2] || "/tmp/package";
const bunny = require(path.resolve(pkg, "index.js"));
const p = bunny.positions;
const lo = [0, 1, 2].map((k) => Math.min(...p.map((v) => v[k])));
const hi = [0, 1, 2].map((k) => Math.max(...p.map((v) => v[k])));
const scale = 1.5 / (hi[1] - lo[1]);
const centre = [(lo[0] + hi[0]) / 2, lo[1], (lo[2] + hi[2]) / 2];
let out = "# The Stanford bunny (npm package bunny 1.0.1, public domain), by scenes/assets/make_bunny.js\n";
for (const v of p) {
  out += `v ${((v[0] - centre[0]) * scale).toFixed(6)} ${((v[1] - centre[1]) * scale).toFixed(6)} ${((v[2] - centre[2]) * scale).toFixed(6)}\n`;
}
for (const c of bunny.cells) {
  out += `f ${c[0] + 1} ${c[1] + 1} ${c[2] + 1}\n`;
}
fs.writeFileSync(path.join(__dirname, "bunny.obj"), out);
console.log(`${p.length} vertices, ${bunny.cells.length} triangles`);
