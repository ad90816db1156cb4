//! The dashboard: static files of web/, embedded in the binary (no build step, nothing from a
//! CDN), served at `/`.
use axum::http::header;
use axum::response::IntoResponse;

/// (URL path, content type, bytes).
pub const FILES: &[(&str, &str, &[u8])] = &[
    ("/", "text/html; charset=utf-8", include_bytes!("../../web/index.html")),
    ("/app.js", "text/javascript; charset=utf-8", include_bytes!("../../web/app.js")),
    ("/style.css", "text/css; charset=utf-8", include_bytes!("../../web/style.css")),
    ("/favicon.svg", "image/svg+xml", include_bytes!("../../web/favicon.svg")),
    (
        "/vendor/chart.js-4.6.3/chart.umd.min.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/vendor/chart.js-4.6.3/chart.umd.min.js"),
    ),
    (
        "/vendor/chart.js-4.6.3/LICENSE.md",
        "text/markdown; charset=utf-8",
        include_bytes!("../../web/vendor/chart.js-4.6.3/LICENSE.md"),
    ),
];

/// A handler serving one embedded file.
pub fn file(index: usize) -> impl Fn() -> std::future::Ready<axum::response::Response> + Clone + Send + 'static {
    move || {
        let (_, ctype, bytes) = FILES[index];
        std::future::ready(
            ([(header::CONTENT_TYPE, ctype), (header::CACHE_CONTROL, "no-cache")], bytes).into_response(),
        )
    }
}
