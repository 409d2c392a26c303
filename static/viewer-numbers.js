// What is typed into a number box reaches the lab as typed, and the box shows the design.
//
// viser's number boxes (Mantine NumberInput over react-number-format) keep only a plain
// decimal: letters vanish as they are typed, "1,7" becomes 17 and "2e0" 20, and an empty box
// sends nothing, so the box could show what the design is not. Here, in the capture phase
// (before the box sees it), a keystroke or paste that would make the box hold anything but
// a plain decimal is kept aside: the box shows it as typed, and when the box is left (Enter,
// Tab, a click elsewhere) the text goes to the lab through the hidden "number typed" text
// input, as {"uuid", "text", "nonce"}, like any widget change (app/viewer/typed.py reads it:
// "2e0" is 2, "1,7" and "abc" are refused by name). The box then shows the design's value
// again. Plain decimals (and the empty box while typing) are left to viser as they are.
(function () {
  "use strict";
  var CHANNEL_LABEL = "number typed";
  var PLAIN = /^[+-]?(\d+\.?\d*|\.\d+)?$/;
  var setValue = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
  var kept = new WeakMap();        // box -> text kept aside (the box shows it)
  var atFocus = new WeakMap();     // box -> its text when it was focused

  function isBox(el) {
    return el instanceof HTMLInputElement && el.classList.contains("mantine-NumberInput-input");
  }

  function sliderOf(box) {
    var row = box.closest(".mantine-Flex-root");
    return row ? row.querySelector(".mantine-Slider-root[id]") : null;
  }

  function uuidOf(box) {
    // A slider's box has an id Mantine made up; viser's own number box has the widget's.
    var s = sliderOf(box);
    if (s) return s.id;
    return box.id && box.id.indexOf("mantine-") !== 0 ? box.id : null;
  }

  function channel() {
    var labels = document.querySelectorAll("label[for]");
    for (var i = 0; i < labels.length; i++) {
      if (labels[i].textContent.trim() === CHANNEL_LABEL) {
        var n = labels[i], input = null;
        while (n && !(input = n.querySelector("input"))) n = n.parentElement;
        return input;
      }
    }
    return null;
  }

  var observer = null;

  function hideChannel() {
    var labels = document.querySelectorAll("label[for]");
    for (var i = 0; i < labels.length; i++) {
      if (labels[i].textContent.trim() !== CHANNEL_LABEL) continue;
      var id = labels[i].getAttribute("for");
      if (document.getElementById("flaplab-typed-" + id)) return;
      var style = document.createElement("style");
      style.id = "flaplab-typed-" + id;
      style.textContent = 'div:has(> div.mantine-Flex-root > div > p > label[for="' + id +
        '"]){display:none !important}';
      document.head.appendChild(style);
      if (observer) observer.disconnect();   // found once: no work on every later change
    }
  }

  function shown(box) {
    // The design's value: the slider's beside a slider, else the text when focused.
    var s = sliderOf(box);
    var thumb = s && s.querySelector('[role="slider"]');
    if (thumb && thumb.getAttribute("aria-valuenow") !== null) {
      return String(Number(thumb.getAttribute("aria-valuenow")));
    }
    return atFocus.has(box) ? atFocus.get(box) : box.value;
  }

  function edited(box, event) {
    var value = box.value, start = box.selectionStart, end = box.selectionEnd;
    var data = event.data || (event.dataTransfer && event.dataTransfer.getData("text")) || "";
    var type = event.inputType || "";
    if (type.indexOf("insert") === 0) {
      return [value.slice(0, start) + data + value.slice(end), start + data.length];
    }
    if (type === "deleteContentBackward" && start === end && start > 0) {
      return [value.slice(0, start - 1) + value.slice(end), start - 1];
    }
    if (type === "deleteContentForward" && start === end) {
      return [value.slice(0, start) + value.slice(end + 1), start];
    }
    if (type.indexOf("delete") === 0) return [value.slice(0, start) + value.slice(end), start];
    return null;
  }

  function onBeforeInput(event) {
    var box = event.target;
    if (!isBox(box)) return;
    var next = edited(box, event);
    if (next === null) return;
    if (!kept.has(box) && PLAIN.test(next[0])) return;     // viser reads it right
    event.preventDefault();
    event.stopPropagation();
    kept.set(box, next[0]);
    setValue.call(box, next[0]);
    box.setSelectionRange(next[1], next[1]);
  }

  function send(box, text) {
    var input = channel(), uuid = uuidOf(box);
    if (!input || !uuid) return;
    var payload = JSON.stringify({ uuid: uuid, text: text, nonce: Date.now() });
    setValue.call(input, payload);
    input.dispatchEvent(new Event("input", { bubbles: true }));
  }

  function commit(box) {
    var text = kept.has(box) ? kept.get(box) : box.value;
    if (!kept.has(box) && text.trim() !== "") return;       // a plain number: viser sent it
    kept.delete(box);
    send(box, text);
    setValue.call(box, shown(box));
  }

  function onKeyDown(event) {
    if (!isBox(event.target)) return;
    if (event.key === "Enter") commit(event.target);
    if (event.key === "Escape" && kept.has(event.target)) {
      kept.delete(event.target);
      setValue.call(event.target, shown(event.target));
    }
  }

  function install() {
    document.addEventListener("beforeinput", onBeforeInput, true);
    document.addEventListener("keydown", onKeyDown, true);
    document.addEventListener("focusin", function (event) {
      if (isBox(event.target)) atFocus.set(event.target, event.target.value);
    }, true);
    document.addEventListener("focusout", function (event) {
      if (isBox(event.target)) commit(event.target);
    }, true);
    observer = new MutationObserver(hideChannel);
    observer.observe(document.body, { childList: true, subtree: true });
  }

  if (document.body) {
    install();
  } else {
    document.addEventListener("DOMContentLoaded", install);
  }
})();
