// One key per camera view of the console: O operator view, T top, S side, F hand follow. A key
// presses the panel's button of that name (the server moves only this console's camera), so a
// key and a click do the same thing. Keys typed into a form field are left alone.
(() => {
  "use strict";
  const KEYS = { o: "Operator view", t: "Top", s: "Side", f: "Hand follow" };

  function typing(target) {
    return target instanceof HTMLElement &&
      (target.isContentEditable || /^(INPUT|TEXTAREA|SELECT)$/.test(target.tagName));
  }

  function button(label) {
    return Array.from(document.querySelectorAll("button")).find(
      (b) => b.textContent.trim() === label,
    );
  }

  window.addEventListener("keydown", (event) => {
    if (event.repeat || event.ctrlKey || event.metaKey || event.altKey) return;
    if (typing(event.target) || typing(document.activeElement)) return;
    const label = KEYS[event.key.toLowerCase()];
    const target = label && button(label);
    if (!target) return;
    event.preventDefault();
    target.click();
    document.documentElement.dataset.atconsoleLastViewKey = label;
  });
})();
