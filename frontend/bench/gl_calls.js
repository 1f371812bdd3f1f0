// Injected before a page's scripts (bench/profile_page.mjs with GL_CALLS=1): times the WebGL calls the main thread
// waits on (a software renderer compiles and links shaders when asked for their status, and a pipeline at its first
// draw), naming each program by its SHADER_NAME define. window.__glCalls holds [what, ms] pairs.
(() => {
  window.__glCalls = [];
  const names = new WeakMap();
  const proto = WebGL2RenderingContext.prototype;
  const wrap = (name, label) => {
    const original = proto[name];
    proto[name] = function (...args) {
      const t0 = performance.now();
      const out = original.apply(this, args);
      const ms = performance.now() - t0;
      if (ms > 20) window.__glCalls.push([`${name} ${label ? label(this, args) : ""}`, Math.round(ms), Math.round(t0)]);
      return out;
    };
  };
  const shaderNames = new WeakMap();
  const source = proto.shaderSource;
  proto.shaderSource = function (shader, text) {
    shaderNames.set(shader, /#define SHADER_NAME (\S+)/.exec(text)?.[1] ?? "?");
    return source.call(this, shader, text);
  };
  const attach = proto.attachShader;
  proto.attachShader = function (program, shader) {
    names.set(program, `${names.get(program) ?? ""} ${shaderNames.get(shader) ?? ""}`.trim());
    return attach.call(this, program, shader);
  };
  let current = "";
  const use = proto.useProgram;
  proto.useProgram = function (program) {
    current = program ? names.get(program) ?? "?" : "";
    return use.call(this, program);
  };
  wrap("getProgramParameter", (_gl, [program]) => names.get(program));
  wrap("getShaderParameter", (_gl, [shader]) => shaderNames.get(shader));
  for (const draw of ["drawArrays", "drawElements", "drawArraysInstanced", "drawElementsInstanced"]) wrap(draw, () => current);
  for (const other of ["readPixels", "getError", "texImage2D", "linkProgram", "compileShader", "getActiveUniform"]) wrap(other);
})();
