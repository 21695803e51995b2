// The repswitch book's script (added by book/_ext/repswitch_book.py).
// Following a link to a folded block (the reproduction report's status links point at the
// claim's details) opens it, so that the reader lands on its content, not on a closed title.
(function () {
  function openTarget() {
    var id = decodeURIComponent(window.location.hash.slice(1));
    var el = id ? document.getElementById(id) : null;
    if (el && el.tagName === "DETAILS") {
      el.open = true;
    }
  }
  window.addEventListener("hashchange", openTarget);
  document.addEventListener("DOMContentLoaded", openTarget);
})();
