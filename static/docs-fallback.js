// /docs without a network: Swagger UI comes from a CDN. If it did not load, list the API from
// /openapi.json instead, so the page is still a usable reference.
(function () {
  if (typeof SwaggerUIBundle !== "undefined") return;
  var root = document.getElementById("swagger-ui");
  root.innerHTML =
    '<main style="font:16px/1.5 system-ui,sans-serif;max-width:50rem;margin:2rem auto;padding:0 1rem">' +
    "<h1>FlapLab API</h1><p>The interactive documentation (Swagger UI) is loaded from a CDN " +
    "that this browser cannot reach. The API works all the same; its OpenAPI description is " +
    'at <a href="/openapi.json">/openapi.json</a>. Routes:</p><dl id="routes"></dl></main>';
  fetch("/openapi.json").then(function (r) { return r.json(); }).then(function (spec) {
    var list = document.getElementById("routes");
    Object.keys(spec.paths).forEach(function (path) {
      Object.keys(spec.paths[path]).forEach(function (method) {
        var op = spec.paths[path][method];
        var dt = document.createElement("dt");
        dt.style.fontFamily = "monospace";
        dt.style.marginTop = "0.8rem";
        dt.textContent = method.toUpperCase() + " " + path;
        var dd = document.createElement("dd");
        dd.textContent = (op.summary || "") + (op.description ? ": " + op.description : "");
        list.appendChild(dt);
        list.appendChild(dd);
      });
    });
  });
})();
