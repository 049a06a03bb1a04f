//! How many clients the view serves at once, and what one more is told.

/// Whether a client may connect while `connected` are: at most `max` at once.
pub fn admit(connected: usize, max: u32) -> bool {
    connected < max as usize
}

/// The answer to a client beyond the cap, before any WebSocket handshake: HTTP 503, which a
/// browser's WebSocket and Node's `ws` report as the connection's failure, with the reason.
pub fn refusal(max: u32) -> String {
    let body = format!(
        "agree_view serves at most {max} client{} at once (parameter max_clients); \
         close another view and connect again\n",
        if max == 1 { "" } else { "s" }
    );
    format!(
        "HTTP/1.1 503 Service Unavailable\r\nContent-Type: text/plain; charset=utf-8\r\n\
         Content-Length: {}\r\nRetry-After: 5\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cap_admits_up_to_max_and_refuses_in_words() {
        assert!(admit(0, 1) && !admit(1, 1));
        assert!(admit(3, 4) && !admit(4, 4) && !admit(9, 4));
        let r = refusal(4);
        assert!(r.starts_with("HTTP/1.1 503 "), "{r}");
        let (head, body) = r.split_once("\r\n\r\n").unwrap();
        assert!(
            head.contains(&format!("Content-Length: {}", body.len())),
            "{r}"
        );
        assert!(
            body.contains("at most 4 clients") && body.contains("max_clients"),
            "{body}"
        );
        assert!(refusal(1).contains("at most 1 client at once"));
    }
}
