//! A request sent until the device's answer shows it took effect. A sample written before its
//! writer has matched the reader is not delivered (volatile QoS), and a secured match waits for
//! the key exchange (a second or more after discovery): a mode request or an e-stop must not
//! depend on being sent at the right moment.

use futures::{FutureExt, Stream, StreamExt};
use std::time::Duration;

/// How often a request is sent, and at most how many times.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Repeat {
    pub every: Duration,
    pub at_most: u32,
}

/// How an e-stop is sent until the device's status shows it: every 100 ms, for at most 5 s
/// (the session's and the live view's alike).
pub const ESTOP_REPEAT: Repeat = Repeat {
    every: Duration::from_millis(100),
    at_most: 50,
};

/// Send with `send`, then again every `repeat.every`, until a sample of `samples` satisfies
/// `confirms`: the number of sends, or None after `repeat.at_most` sends without it. Samples
/// already waiting in `samples` are dropped first, so only an answer to this request counts.
pub async fn until_confirmed<M, E>(
    mut send: impl FnMut(),
    samples: &mut (impl Stream<Item = Result<M, E>> + Unpin),
    confirms: impl Fn(&M) -> bool,
    repeat: Repeat,
) -> Option<u32> {
    while let Some(Some(_)) = samples.next().now_or_never() {}
    for attempt in 1..=repeat.at_most {
        send();
        let deadline = tokio::time::Instant::now() + repeat.every;
        while let Ok(Some(item)) = tokio::time::timeout_at(deadline, samples.next()).await {
            if item.is_ok_and(|m| confirms(&m)) {
                return Some(attempt);
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU32, Ordering};
    use std::sync::Arc;

    const FAST: Repeat = Repeat {
        every: Duration::from_millis(20),
        at_most: 5,
    };

    /// A device that answers the `n`th request (and sends stale answers before any).
    fn device(
        answer_at: u32,
        sent: Arc<AtomicU32>,
    ) -> (impl FnMut(), impl Stream<Item = Result<u32, ()>> + Unpin) {
        let (tx, rx) = futures::channel::mpsc::unbounded();
        // A stale confirmation from before the request must not count.
        tx.unbounded_send(Ok(answer_at)).unwrap();
        let send = move || {
            let n = sent.fetch_add(1, Ordering::SeqCst) + 1;
            tx.unbounded_send(Err(())).unwrap();
            tx.unbounded_send(Ok(n)).unwrap();
        };
        (send, rx)
    }

    #[tokio::test]
    async fn repeats_until_the_answer_and_counts_the_sends() {
        let sent = Arc::new(AtomicU32::new(0));
        let (send, mut rx) = device(3, sent.clone());
        let n = until_confirmed(send, &mut rx, |m| *m == 3, FAST).await;
        assert_eq!(n, Some(3));
        assert_eq!(sent.load(Ordering::SeqCst), 3);
    }

    #[tokio::test]
    async fn gives_up_after_at_most_sends() {
        let sent = Arc::new(AtomicU32::new(0));
        let (send, mut rx) = device(9, sent.clone());
        let n = until_confirmed(send, &mut rx, |m| *m == 9, FAST).await;
        assert_eq!(n, None);
        assert_eq!(sent.load(Ordering::SeqCst), 5);
    }
}
