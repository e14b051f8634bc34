//! `brooks view --serve`: the same page on 127.0.0.1, for traces too large to inline. The
//! page asks for `index.json` and then one episode at a time, read from the trace file where
//! the index found it. Requests are answered one after another (one reader, one browser).

use super::page::PageData;
use super::{html, IndexedTrace};
use brooks_tasks::TaskRegistry;
use std::error::Error;
use tiny_http::{Header, Response, Server};

/// Listen on 127.0.0.1:`port` (0: a free one) before any trace is read, so that a busy port
/// fails at once rather than after indexing a large file.
pub fn listen(port: u16) -> Result<Server, Box<dyn Error>> {
    Ok(Server::http(("127.0.0.1", port)).map_err(|e| format!("cannot listen on 127.0.0.1:{port}: {e}"))?)
}

pub fn serve(
    server: Server,
    data: PageData,
    mut traces: Vec<IndexedTrace>,
    tasks: &TaskRegistry,
) -> Result<(), Box<dyn Error>> {
    let address = server.server_addr().to_ip().ok_or("the server has no IP address")?;
    let page = html::served(&data.title);
    let index = serde_json::to_string(&data)?;
    println!("serving {} on http://{address}/ (Ctrl-C stops)", data.title);
    let port = address.port();
    for request in server.incoming_requests() {
        let url = request.url().split('?').next().unwrap_or("").to_string();
        // Only pages of this server may read the traces: a page elsewhere whose host name
        // re-points to 127.0.0.1 (DNS rebinding) sends its own name as the Host.
        let host_ok = request
            .headers()
            .iter()
            .find(|h| h.field.equiv("Host"))
            .is_some_and(|h| is_local_host(h.value.as_str(), port));
        let (status, body, kind) = match url.as_str() {
            _ if !host_ok => (
                403,
                "forbidden: not a local host".to_string(),
                "text/plain; charset=utf-8",
            ),
            "/" | "/index.html" => (200, page.clone(), "text/html; charset=utf-8"),
            "/index.json" => (200, index.clone(), "application/json"),
            path => match episode_request(path) {
                Some((t, k)) if t < traces.len() => match traces[t].episode_view(t, k, tasks) {
                    Ok(view) => match serde_json::to_string(&view) {
                        Ok(json) => (200, json, "application/json"),
                        Err(e) => (500, e.to_string(), "text/plain; charset=utf-8"),
                    },
                    Err(e) => (404, e.to_string(), "text/plain; charset=utf-8"),
                },
                _ => (404, format!("no such page: {path}"), "text/plain; charset=utf-8"),
            },
        };
        tracing::debug!(url, status, "view --serve");
        let mut response = Response::from_string(body).with_status_code(status);
        if let Ok(header) = Header::from_bytes("Content-Type", kind) {
            response = response.with_header(header);
        }
        if let Err(e) = request.respond(response) {
            tracing::warn!("view --serve: {url}: {e}");
        }
    }
    Ok(())
}

/// Whether a Host header names this server on the loopback.
fn is_local_host(host: &str, port: u16) -> bool {
    ["127.0.0.1", "localhost"]
        .iter()
        .any(|name| host == format!("{name}:{port}"))
}

/// `/episode/<trace>/<episode>.json` → (trace, episode).
fn episode_request(path: &str) -> Option<(usize, u64)> {
    let rest = path.strip_prefix("/episode/")?.strip_suffix(".json")?;
    let (t, k) = rest.split_once('/')?;
    Some((t.parse().ok()?, k.parse().ok()?))
}

#[cfg(test)]
mod tests {
    use super::{episode_request, is_local_host};

    #[test]
    fn only_the_loopback_names_are_served() {
        assert!(is_local_host("127.0.0.1:8080", 8080));
        assert!(is_local_host("localhost:8080", 8080));
        assert!(!is_local_host("evil.example:8080", 8080));
        assert!(!is_local_host("127.0.0.1:8081", 8080));
    }

    #[test]
    fn episode_paths_name_a_trace_and_an_episode() {
        assert_eq!(episode_request("/episode/1/42.json"), Some((1, 42)));
        assert_eq!(episode_request("/episode/1/42"), None);
        assert_eq!(episode_request("/episode/x/42.json"), None);
        assert_eq!(episode_request("/index.json"), None);
    }
}
