// Tell the lab which tabs of the left panel this page shows (see app/viewer/tabs.py).
//
// viser does not report the selected tab; each tab starts with an empty
// <div data-flaplab-tab="<name>">, and this page's own hidden text input (named by
// <span data-flaplab-tabs-input="<uuid>">) receives the names of the tabs whose marker is
// laid out, or nothing while the page is hidden. The lab's hidden panels then do no work.
(function () {
  "use strict";
  var scheduled = false;
  var sent = null;

  function input() {
    var tag = document.querySelector("[data-flaplab-tabs-input]");
    var uuid = tag && tag.getAttribute("data-flaplab-tabs-input");
    var node = uuid && document.querySelector('label[for="' + uuid + '"]');
    var found = null;
    while (node && !(found = node.querySelector("input"))) {
      node = node.parentElement;
    }
    return found;
  }

  function shown() {
    if (document.hidden) {
      return "";
    }
    var names = [];
    document.querySelectorAll("[data-flaplab-tab]").forEach(function (marker) {
      if (marker.offsetParent !== null) {
        names.push(marker.getAttribute("data-flaplab-tab"));
      }
    });
    return names.sort().join(",");
  }

  function update() {
    scheduled = false;
    var box = input();
    var value = shown();
    if (!box || (value === sent && box.value === value)) {
      return;
    }
    sent = value;
    Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set.call(box, value);
    box.dispatchEvent(new Event("input", { bubbles: true }));
  }

  function schedule() {
    if (!scheduled) {
      scheduled = true;
      window.setTimeout(update, 150);
    }
  }

  function install() {
    new MutationObserver(schedule).observe(document.body, {
      childList: true, subtree: true, attributes: true,
      attributeFilter: ["class", "style", "hidden", "aria-selected", "data-active"],
    });
    document.addEventListener("visibilitychange", schedule);
    document.addEventListener("click", schedule, true);
    schedule();
  }

  if (document.body) {
    install();
  } else {
    document.addEventListener("DOMContentLoaded", install);
  }
})();
