//! A small W3C WebDriver client for the browser tests: Debian's `chromedriver`
//! (package `chromium-driver`, which `scripts/dev` installs) driving headless
//! Chromium with the options of [`super::CHROMIUM_ARGS`], over HTTP with `ureq`.
//!
//! The tests use a page as a person does, through WebDriver's input actions
//! (pointer moves, drags, the wheel, keys), and read back what it shows with
//! scripts run in the page (a canvas's pixels, an element's text).

use serde_json::{json, Value};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The largest answer read (a screenshot or a canvas's pixels in base64).
const MAX_ANSWER: u64 = 256 << 20;

/// A browser session: a chromedriver of its own and one Chromium window.
pub struct Browser {
    driver: Child,
    base: String,
    agent: ureq::Agent,
    _profile: tempfile::TempDir,
}

/// A page element, by its WebDriver reference.
#[derive(Clone, Debug)]
pub struct Element(pub Value);

impl Element {
    fn id(&self) -> &str {
        self.0.as_object().and_then(|o| o.values().next()).and_then(Value::as_str).expect("an element reference")
    }
}

impl Browser {
    /// Starts chromedriver on a free port and a headless Chromium of `width × height`.
    pub fn start(width: u32, height: u32) -> Browser {
        let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let driver = Command::new("chromedriver")
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| {
                panic!(
                    "cannot run chromedriver ({e}): `scripts/dev test` installs it (apt-get install chromium-driver)"
                )
            });
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .http_status_as_error(false)
            .timeout_global(Some(Duration::from_secs(120)))
            .build()
            .into();
        let profile = tempfile::tempdir().unwrap();
        let mut browser = Browser { driver, base: format!("http://127.0.0.1:{port}"), agent, _profile: profile };
        let start = Instant::now();
        while browser.agent.get(format!("{}/status", browser.base)).call().is_err() {
            assert!(start.elapsed() < Duration::from_secs(20), "chromedriver did not start on port {port}");
            std::thread::sleep(Duration::from_millis(50));
        }
        let mut args: Vec<String> = super::CHROMIUM_ARGS.iter().map(|s| s.to_string()).collect();
        args.push(format!("--user-data-dir={}", browser._profile.path().display()));
        args.push(format!("--window-size={width},{height}"));
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {"binary": "/usr/bin/chromium", "args": args},
        }}});
        let session = browser.send("POST", "/session", Some(caps));
        let id = session["sessionId"].as_str().unwrap_or_else(|| panic!("no session: {session}")).to_string();
        browser.base = format!("{}/session/{id}", browser.base);
        browser
    }

    /// A WebDriver command; panics with the driver's message on an error.
    fn send(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        let url = format!("{}{path}", self.base);
        let response = match (method, body) {
            ("GET", _) => self.agent.get(&url).call(),
            ("DELETE", _) => self.agent.delete(&url).call(),
            (_, body) => self
                .agent
                .post(&url)
                .header("Content-Type", "application/json")
                .send(body.unwrap_or(json!({})).to_string()),
        };
        let mut response = response.unwrap_or_else(|e| panic!("WebDriver {method} {path}: {e}"));
        let status = response.status();
        let text = response.body_mut().with_config().limit(MAX_ANSWER).read_to_string().unwrap();
        let value: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("WebDriver {path}: {e}: {text}"));
        assert!(status.is_success(), "WebDriver {method} {path}: {status} {}", value["value"]);
        value["value"].clone()
    }

    /// Opens `url` and waits for it to load.
    pub fn goto(&self, url: &str) {
        self.send("POST", "/url", Some(json!({"url": url})));
    }

    /// The page's URL now.
    pub fn url(&self) -> String {
        self.send("GET", "/url", None).as_str().unwrap().to_string()
    }

    /// Runs `script` (a function body; `arguments` holds `args`) in the page.
    pub fn run(&self, script: &str, args: Value) -> Value {
        self.send("POST", "/execute/sync", Some(json!({"script": script, "args": args})))
    }

    /// Waits for the page to draw two more frames (what an input asked for is then
    /// on its canvases).
    pub fn settle(&self) {
        let script = "const done = arguments[arguments.length - 1]; requestAnimationFrame(() => requestAnimationFrame(() => done(true)));";
        self.send("POST", "/execute/async", Some(json!({"script": script, "args": []})));
    }

    /// Runs `script` until it returns something other than `null` or `false`, at
    /// most `seconds`; panics saying `what` it waited for.
    pub fn wait_for(&self, what: &str, seconds: f64, script: &str) -> Value {
        let start = Instant::now();
        loop {
            let v = self.run(script, json!([]));
            if !(v.is_null() || v == json!(false)) {
                return v;
            }
            assert!(start.elapsed().as_secs_f64() < seconds, "waited {seconds} s for {what}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The first element `css` selects.
    pub fn find(&self, css: &str) -> Element {
        Element(self.send("POST", "/element", Some(json!({"using": "css selector", "value": css}))))
    }

    /// Clicks `element` (WebDriver's element click: scrolled into view, the centre).
    pub fn click(&self, element: &Element) {
        self.send("POST", &format!("/element/{}/click", element.id()), Some(json!({})));
    }

    /// Clears a text field and types `text` into it.
    pub fn type_into(&self, element: &Element, text: &str) {
        self.send("POST", &format!("/element/{}/clear", element.id()), Some(json!({})));
        self.send("POST", &format!("/element/{}/value", element.id()), Some(json!({"text": text})));
    }

    /// Presses and releases `key` (a character, or a WebDriver key code such as
    /// `\u{E007}`, Enter) with the focus where it is.
    pub fn press(&self, key: &str) {
        let actions = json!([{"type": "key", "id": "keyboard", "actions": [
            {"type": "keyDown", "value": key}, {"type": "keyUp", "value": key}]}]);
        self.actions(actions);
    }

    fn actions(&self, actions: Value) {
        self.send("POST", "/actions", Some(json!({"actions": actions})));
        self.send("DELETE", "/actions", None);
    }

    /// Moves the mouse to `(x, y)` pixels from `element`'s top-left corner; returns
    /// where it went, from that corner (WebDriver moves by whole pixels from the
    /// element's centre, itself rounded down).
    pub fn hover(&self, element: &Element, x: f64, y: f64) -> (f64, f64) {
        let (dx, dy) = self.offset_from_centre(element, x, y);
        self.actions(json!([{"type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"}, "actions": [
            {"type": "pointerMove", "duration": 0, "origin": element.0, "x": dx, "y": dy}]}]));
        let r = self.rect(element);
        ((r.0 + r.2 / 2.0).floor() + dx as f64 - r.0, (r.1 + r.3 / 2.0).floor() + dy as f64 - r.1)
    }

    /// Clicks with the mouse at `(x, y)` pixels from `element`'s top-left corner
    /// (whatever is on top there gets the click, as for a person).
    pub fn click_at(&self, element: &Element, x: f64, y: f64) {
        let (dx, dy) = self.offset_from_centre(element, x, y);
        self.actions(json!([{"type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"}, "actions": [
            {"type": "pointerMove", "duration": 0, "origin": element.0, "x": dx, "y": dy},
            {"type": "pointerDown", "button": 0}, {"type": "pointerUp", "button": 0}]}]));
    }

    /// Drags with the left button from `(x, y)` pixels from `element`'s top-left
    /// corner, by `(by_x, by_y)`, in `steps` moves.
    pub fn drag(&self, element: &Element, (x, y): (f64, f64), (by_x, by_y): (f64, f64), steps: u32) {
        let (dx, dy) = self.offset_from_centre(element, x, y);
        let mut moves = vec![
            json!({"type": "pointerMove", "duration": 0, "origin": element.0, "x": dx, "y": dy}),
            json!({"type": "pointerDown", "button": 0}),
        ];
        // Each move relative to the last; the rounding of each step is taken up by the last.
        let (mut done_x, mut done_y) = (0i64, 0i64);
        for i in 1..=steps {
            let f = i as f64 / steps as f64;
            let (to_x, to_y) = ((by_x * f).round() as i64, (by_y * f).round() as i64);
            moves.push(json!({"type": "pointerMove", "duration": 10, "origin": "pointer", "x": to_x - done_x, "y": to_y - done_y}));
            (done_x, done_y) = (to_x, to_y);
        }
        moves.push(json!({"type": "pointerUp", "button": 0}));
        self.actions(
            json!([{"type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"}, "actions": moves}]),
        );
    }

    /// Turns the mouse wheel over `(x, y)` pixels from `element`'s top-left corner:
    /// `delta_y < 0` scrolls up (the viewer zooms in).
    pub fn wheel(&self, element: &Element, x: f64, y: f64, delta_y: i64) {
        let (dx, dy) = self.offset_from_centre(element, x, y);
        self.actions(json!([{"type": "wheel", "id": "wheel", "actions": [
            {"type": "scroll", "duration": 0, "origin": element.0, "x": dx, "y": dy, "deltaX": 0, "deltaY": delta_y}]}]));
    }

    /// WebDriver places pointers relative to an element's centre, in whole CSS pixels.
    fn offset_from_centre(&self, element: &Element, x: f64, y: f64) -> (i64, i64) {
        let r = self.rect(element);
        ((x - r.2 / 2.0).round() as i64, (y - r.3 / 2.0).round() as i64)
    }

    /// `element`'s box in the page: x, y, width, height (CSS pixels).
    pub fn rect(&self, element: &Element) -> (f64, f64, f64, f64) {
        let r = self.send("GET", &format!("/element/{}/rect", element.id()), None);
        let f = |k: &str| r[k].as_f64().unwrap();
        (f("x"), f("y"), f("width"), f("height"))
    }

    /// A PNG screenshot of the window, written to `path`.
    pub fn screenshot(&self, path: &std::path::Path) -> image::RgbaImage {
        use base64::Engine as _;
        let b64 = self.send("GET", "/screenshot", None);
        let bytes = base64::engine::general_purpose::STANDARD.decode(b64.as_str().unwrap()).unwrap();
        std::fs::write(path, &bytes).unwrap();
        image::load_from_memory(&bytes).unwrap().to_rgba8()
    }

    /// The RGBA pixels of the canvas `css` selects, as the page drew them.
    pub fn canvas_pixels(&self, css: &str) -> image::RgbaImage {
        use base64::Engine as _;
        let v = self.run(
            "const c = document.querySelector(arguments[0]);
             const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
             let s = ''; for (let i = 0; i < d.length; i += 0x8000) s += String.fromCharCode.apply(null, d.subarray(i, i + 0x8000));
             return [c.width, c.height, btoa(s)];",
            json!([css]),
        );
        let (w, h) = (v[0].as_u64().unwrap() as u32, v[1].as_u64().unwrap() as u32);
        let bytes = base64::engine::general_purpose::STANDARD.decode(v[2].as_str().unwrap()).unwrap();
        image::RgbaImage::from_raw(w, h, bytes).expect("w × h × 4 bytes")
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.agent.delete(&self.base).call();
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}
