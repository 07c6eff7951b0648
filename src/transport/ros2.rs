//! The ROS 2 graph over Zenoh, as rmw_zenoh speaks it (names in [`crate::ros2::names`]): a
//! node's liveliness token, subscriptions and publishers on topic keys with their own tokens,
//! and the attachment every rmw_zenoh sample carries (sequence number, source timestamp and the
//! publisher's GID, in zenoh-ext's serialisation: `i64`, `i64`, 16 length-prefixed bytes).
//!
//! A subscription's callback runs on Zenoh's receiving task: it must only copy the payload into
//! a bounded queue (the daemon's ROS 2 source does).

use std::future::IntoFuture;
use std::sync::atomic::{AtomicU64, Ordering};

use zenoh::liveliness::LivelinessToken;
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;
use zenoh::Wait;

use super::camera::{DeclareError, ZenohError};
use crate::ros2::names::{self, Distro, Endpoint, NodeName, Qos, TopicName};

/// Node ids, unique within the process (and so within its sessions).
static NEXT_NODE_ID: AtomicU64 = AtomicU64::new(0);

/// A ROS 2 node: its liveliness token, the counter of its endpoints' ids.
pub struct Ros2Node {
    session: zenoh::Session,
    name: NodeName,
    distro: Distro,
    owner: String,
    token: LivelinessToken,
    next_entity: AtomicU64,
}

/// A subscription: the Zenoh subscriber and its token.
pub struct Ros2Subscription {
    subscriber: zenoh::pubsub::Subscriber<()>,
    token: LivelinessToken,
}

/// A publisher: the Zenoh publisher, its token, GID and sequence number.
pub struct Ros2Publisher {
    publisher: zenoh::pubsub::Publisher<'static>,
    token: LivelinessToken,
    gid: [u8; 16],
    seq: i64,
}

fn err(owner: &str, what: &'static str, key: &str, reason: impl std::fmt::Display) -> DeclareError {
    DeclareError {
        camera: owner.to_string(),
        what,
        key: key.to_string(),
        reason: reason.to_string(),
    }
}

fn zenoh_err(e: impl std::fmt::Display) -> ZenohError {
    ZenohError(e.to_string())
}

impl Ros2Node {
    /// Declares node `name` in `namespace` (absolute, `/` for the root) on ROS 2 domain
    /// `domain`; `owner` names it in errors (the camera).
    pub async fn declare(
        session: &zenoh::Session,
        domain: u32,
        distro: Distro,
        namespace: &str,
        name: &str,
        owner: &str,
    ) -> Result<Self, DeclareError> {
        let name = NodeName {
            domain,
            zid: session.zid().to_string(),
            node_id: NEXT_NODE_ID.fetch_add(1, Ordering::Relaxed),
            namespace: namespace.to_string(),
            name: name.to_string(),
        };
        let key = name.token();
        let token = session
            .liveliness()
            .declare_token(key.clone())
            .into_future()
            .await
            .map_err(|e| err(owner, "ROS 2 node token", &key, e))?;
        Ok(Self {
            session: session.clone(),
            next_entity: AtomicU64::new(name.node_id + 1),
            name,
            distro,
            owner: owner.to_string(),
            token,
        })
    }

    fn endpoint(
        &self,
        kind: Endpoint,
        topic: &TopicName,
        type_name: &str,
        qos: Qos,
    ) -> Result<(String, String), DeclareError> {
        let hash = self
            .distro
            .type_hash(type_name)
            .map_err(|e| err(&self.owner, "ROS 2 endpoint", topic.as_str(), e))?;
        let id = self.next_entity.fetch_add(1, Ordering::Relaxed);
        let token = self
            .name
            .endpoint_token(id, kind, topic, type_name, &hash, qos);
        let key = names::topic_key(self.name.domain, topic, type_name, &hash);
        Ok((key, token))
    }

    async fn token(&self, what: &'static str, key: &str) -> Result<LivelinessToken, DeclareError> {
        self.session
            .liveliness()
            .declare_token(key.to_string())
            .into_future()
            .await
            .map_err(|e| err(&self.owner, what, key, e))
    }

    /// Subscribes to `topic` of `type_name`, whatever type hash its publishers send (the
    /// token announces this distribution's); `on_payload` gets each sample's CDR bytes on Zenoh's
    /// receiving task.
    pub async fn subscribe(
        &self,
        topic: &TopicName,
        type_name: &str,
        qos: Qos,
        on_payload: impl Fn(Vec<u8>) + Send + Sync + 'static,
    ) -> Result<Ros2Subscription, DeclareError> {
        let (_, token_key) = self.endpoint(Endpoint::Subscription, topic, type_name, qos)?;
        let key = names::topic_key_any_hash(self.name.domain, topic, type_name);
        let subscriber = self
            .session
            .declare_subscriber(key.clone())
            .callback(move |sample: Sample| on_payload(sample.payload().to_bytes().into_owned()))
            .into_future()
            .await
            .map_err(|e| err(&self.owner, "ROS 2 subscription", &key, e))?;
        let token = self.token("ROS 2 subscription token", &token_key).await?;
        Ok(Ros2Subscription { subscriber, token })
    }

    /// Declares a publisher of `type_name` on `topic` (congestion control `Drop`: publishing
    /// never waits for the network).
    pub async fn publisher(
        &self,
        topic: &TopicName,
        type_name: &str,
        qos: Qos,
    ) -> Result<Ros2Publisher, DeclareError> {
        let (key, token_key) = self.endpoint(Endpoint::Publisher, topic, type_name, qos)?;
        let publisher = self
            .session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Drop)
            .into_future()
            .await
            .map_err(|e| err(&self.owner, "ROS 2 publisher", &key, e))?;
        let token = self.token("ROS 2 publisher token", &token_key).await?;
        Ok(Ros2Publisher {
            publisher,
            token,
            gid: names::gid(&token_key),
            seq: 0,
        })
    }

    pub async fn undeclare(self) -> Result<(), ZenohError> {
        self.token.undeclare().await.map_err(zenoh_err)
    }
}

impl Ros2Subscription {
    pub async fn undeclare(self) -> Result<(), ZenohError> {
        self.token.undeclare().await.map_err(zenoh_err)?;
        self.subscriber.undeclare().await.map_err(zenoh_err)
    }
}

/// rmw_zenoh's attachment: sequence number, source timestamp (Unix ns) and GID.
pub fn attachment(seq: i64, timestamp_ns: i64, gid: &[u8; 16]) -> zenoh::bytes::ZBytes {
    zenoh_ext::z_serialize(&(seq, timestamp_ns, *gid))
}

/// The fields of an rmw_zenoh attachment, `None` when it is not one.
pub fn parse_attachment(bytes: &zenoh::bytes::ZBytes) -> Option<(i64, i64, [u8; 16])> {
    zenoh_ext::z_deserialize::<(i64, i64, [u8; 16])>(bytes).ok()
}

impl Ros2Publisher {
    /// Publishes one CDR payload with its attachment (sequence numbers count from 1).
    pub fn put(&mut self, cdr: &[u8]) -> Result<(), ZenohError> {
        self.seq += 1;
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX));
        self.publisher
            .put(cdr.to_vec())
            .attachment(attachment(self.seq, now, &self.gid))
            .wait()
            .map_err(zenoh_err)
    }

    /// The publisher's GID (in every sample's attachment).
    pub fn gid(&self) -> [u8; 16] {
        self.gid
    }

    pub async fn undeclare(self) -> Result<(), ZenohError> {
        self.token.undeclare().await.map_err(zenoh_err)?;
        self.publisher.undeclare().await.map_err(zenoh_err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_attachment_is_33_bytes_of_two_i64_and_a_prefixed_gid() {
        let gid: [u8; 16] = std::array::from_fn(|i| i as u8);
        let a = attachment(7, -2, &gid);
        let b = a.to_bytes();
        let mut want = Vec::new();
        want.extend_from_slice(&7i64.to_le_bytes());
        want.extend_from_slice(&(-2i64).to_le_bytes());
        want.push(16);
        want.extend_from_slice(&gid);
        assert_eq!(b.as_ref(), want.as_slice());
        assert_eq!(parse_attachment(&a), Some((7, -2, gid)));
    }
}
