// The tab title names the design shown: "FlapLab - <design>".
//
// The viewer's status banner carries a hidden <span data-flaplab-title="..."> (see
// app/viewer/text.py `title_tag`); this copies it to document.title whenever it changes.
(function () {
  "use strict";
  var scheduled = false;

  function update() {
    scheduled = false;
    var tag = document.querySelector("[data-flaplab-title]");
    var title = tag && tag.getAttribute("data-flaplab-title");
    if (title && document.title !== title) {
      document.title = title;
    }
  }

  function schedule() {
    if (!scheduled) {
      scheduled = true;
      window.setTimeout(update, 100);   // not requestAnimationFrame: it waits in a background tab
    }
  }

  function install() {
    new MutationObserver(schedule).observe(document.body, {
      childList: true, subtree: true, attributes: true, attributeFilter: ["data-flaplab-title"],
    });
    schedule();
  }

  if (document.body) {
    install();
  } else {
    document.addEventListener("DOMContentLoaded", install);
  }
})();
