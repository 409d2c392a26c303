// Arrow keys (and the WASD/QE camera keys) on a focused slider move the slider only.
//
// viser's camera listens for these keys on `document` and skips only INPUT, TEXTAREA and
// SELECT targets, not the sliders' role="slider" thumbs, so without this the view swings
// round while a student steps a slider. React handles the key at its root first (the
// slider moves); this listener on <body>, below `document`, then keeps it from the camera.
(function () {
  "use strict";
  var CAMERA_KEYS = [
    "ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight", "PageUp", "PageDown", "Home", "End",
    "w", "a", "s", "d", "q", "e", "W", "A", "S", "D", "Q", "E",
  ];

  function fromSlider(event) {
    var target = event.target;
    return target instanceof Element && target.closest('[role="slider"]') !== null;
  }

  function stop(event) {
    if (CAMERA_KEYS.indexOf(event.key) >= 0 && fromSlider(event)) {
      event.stopPropagation();
    }
  }

  function install() {
    document.body.addEventListener("keydown", stop);
    document.body.addEventListener("keyup", stop);
  }

  if (document.body) {
    install();
  } else {
    document.addEventListener("DOMContentLoaded", install);
  }
})();
