//! agvlab's participant on the ROS 2 graph: one ros2-client node (RustDDS underneath,
//! no ROS 2 installation), its publishers and subscriptions, and the wait for a
//! command.

use std::time::{Duration, Instant};

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
};
use serde::Serialize;
use serde::de::DeserializeOwned;

use super::msg::{
    AckermannDriveStamped, Clock, Imu, JointState, MessageType, NavSatFix, Odometry, Path,
    PoseWithCovarianceStamped, TfMessage,
};

/// Why the graph could not be joined or used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("ROS 2: {0}")]
pub struct GraphError(pub String);

fn err(what: &str) -> impl Fn(String) -> GraphError + '_ {
    move |e| GraphError(format!("{what}: {e}"))
}

/// ROS 2's default QoS (`rmw_qos_profile_default`): reliable, volatile, keep last 10.
/// A full send window drops the sample rather than stalling the simulation.
#[must_use]
pub fn default_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// Latched (`transient_local`, keep last 1): what a late subscriber gets at once, as
/// map and path topics are.
#[must_use]
pub fn latched_qos() -> QosProfile {
    default_qos()
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// A sensor's publisher, by the message its kind has.
pub enum SensorPublisher {
    /// `sensor_msgs/Imu`.
    Imu(Publisher<Imu>),
    /// `sensor_msgs/NavSatFix` and the same fix as a pose in `map`.
    Gnss(Box<(Publisher<NavSatFix>, Publisher<PoseWithCovarianceStamped>)>),
    /// `sensor_msgs/JointState` (wheel speeds; the chapter's sensors, channel by channel).
    Joints(Publisher<JointState>),
}

/// agvlab's node: the topics of docs/src/ros2.md.
pub struct Graph {
    /// Kept alive with the node.
    _context: Context,
    node: ros2_client::Node,
    /// `/clock`.
    pub clock: Publisher<Clock>,
    /// `/tf`.
    pub tf: Publisher<TfMessage>,
    /// `/odom`.
    pub odom: Publisher<Odometry>,
    /// `/reference/path` (latched).
    pub path: Publisher<Path>,
    /// `/reference/odom`: the reference sample at each control step.
    pub reference: Publisher<Odometry>,
    /// The sensors' topics, by sensor index.
    pub sensors: Vec<(String, SensorPublisher)>,
    /// `/ackermann_cmd`.
    pub ackermann: Subscription<AckermannDriveStamped>,
    /// `/actuator_cmd`.
    pub actuator: Subscription<JointState>,
}

/// A command from the graph.
#[derive(Debug, Clone, PartialEq)]
pub enum Received {
    /// From `/ackermann_cmd`.
    Ackermann(AckermannDriveStamped),
    /// From `/actuator_cmd`.
    Actuator(JointState),
}

impl Received {
    /// Its stamp, s.
    #[must_use]
    pub fn stamp_s(&self) -> f64 {
        match self {
            Self::Ackermann(m) => m.header.stamp.secs(),
            Self::Actuator(m) => m.header.stamp.secs(),
        }
    }

    /// Its stamp.
    #[must_use]
    pub fn stamp(&self) -> super::msg::Time {
        match self {
            Self::Ackermann(m) => m.header.stamp,
            Self::Actuator(m) => m.header.stamp,
        }
    }
}

impl Graph {
    /// Joins domain `domain` as node `name` and creates every topic; `sensors`: per
    /// sensor its topic (`/imu/data`, …) and kind.
    ///
    /// # Errors
    /// [`GraphError`] when DDS cannot start (no network interface, ports taken).
    pub fn join(
        domain: u16,
        name: &str,
        sensors: &[(String, SensorTopic)],
    ) -> Result<Self, GraphError> {
        let context = Context::with_options(ContextOptions::new().domain_id(domain))
            .map_err(|e| GraphError(format!("cannot start DDS on domain {domain}: {e}")))?;
        let mut node = context
            .new_node(
                NodeName::new("/", name)
                    .map_err(|e| GraphError(format!("node name {name:?}: {e}")))?,
                NodeOptions::new()
                    .enable_rosout(false)
                    .start_parameter_services(false),
            )
            .map_err(|e| GraphError(format!("cannot create node {name:?}: {e}")))?;
        let qos = default_qos();
        let latched = latched_qos();
        let clock = publisher::<Clock>(&mut node, "/clock", &qos)?;
        let tf = publisher::<TfMessage>(&mut node, "/tf", &qos)?;
        let odom = publisher::<Odometry>(&mut node, "/odom", &qos)?;
        let path = publisher::<Path>(&mut node, "/reference/path", &latched)?;
        let reference = publisher::<Odometry>(&mut node, "/reference/odom", &qos)?;
        let mut pubs = Vec::new();
        for (topic, kind) in sensors {
            let p = match kind {
                SensorTopic::Imu => SensorPublisher::Imu(publisher::<Imu>(&mut node, topic, &qos)?),
                SensorTopic::Gnss => SensorPublisher::Gnss(Box::new((
                    publisher::<NavSatFix>(&mut node, &format!("{topic}/fix"), &qos)?,
                    publisher::<PoseWithCovarianceStamped>(
                        &mut node,
                        &format!("{topic}/pose"),
                        &qos,
                    )?,
                ))),
                SensorTopic::Joints => {
                    SensorPublisher::Joints(publisher::<JointState>(&mut node, topic, &qos)?)
                }
            };
            pubs.push((topic.clone(), p));
        }
        let ackermann = subscription::<AckermannDriveStamped>(&mut node, "/ackermann_cmd", &qos)?;
        let actuator = subscription::<JointState>(&mut node, "/actuator_cmd", &qos)?;
        Ok(Self {
            _context: context,
            node,
            clock,
            tf,
            odom,
            path,
            reference,
            sensors: pubs,
            ackermann,
            actuator,
        })
    }

    /// The node's fully qualified name.
    #[must_use]
    pub fn name(&self) -> String {
        self.node.fully_qualified_name()
    }

    /// The next command that has arrived, if any (`/ackermann_cmd` first).
    ///
    /// # Errors
    /// A message that could not be read (not in the type's wire form), naming the topic.
    pub fn poll(&self) -> Result<Option<Received>, GraphError> {
        if let Some((m, _)) = self
            .ackermann
            .take()
            .map_err(|e| GraphError(format!("/ackermann_cmd: {e}")))?
        {
            return Ok(Some(Received::Ackermann(m)));
        }
        Ok(self
            .actuator
            .take()
            .map_err(|e| GraphError(format!("/actuator_cmd: {e}")))?
            .map(|(m, _)| Received::Actuator(m)))
    }

    /// Waits up to `timeout` for a command `accept` takes, calling `again` every
    /// `every` (to publish the step's messages again for a subscriber that joined
    /// since); commands `accept` refuses (stale stamps) are dropped.
    ///
    /// # Errors
    /// The timeout, or a message that could not be read.
    pub fn wait(
        &self,
        timeout: Duration,
        every: Duration,
        mut accept: impl FnMut(&Received) -> bool,
        mut again: impl FnMut(&Self),
    ) -> Result<Option<Received>, GraphError> {
        let start = Instant::now();
        let mut last = start;
        loop {
            while let Some(r) = self.poll()? {
                if accept(&r) {
                    return Ok(Some(r));
                }
            }
            let now = Instant::now();
            if now - start >= timeout {
                return Ok(None);
            }
            if now - last >= every {
                again(self);
                last = now;
            }
            std::thread::sleep(Duration::from_micros(50));
        }
    }
}

/// What a sensor publishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorTopic {
    /// `sensor_msgs/Imu`.
    Imu,
    /// `<topic>/fix` (`sensor_msgs/NavSatFix`) and `<topic>/pose`.
    Gnss,
    /// `sensor_msgs/JointState`.
    Joints,
}

fn type_name<T: MessageType>() -> MessageTypeName {
    MessageTypeName::new(T::TYPE.0, T::TYPE.1)
}

fn topic_name(topic: &str) -> Result<Name, GraphError> {
    let (ns, base) = topic.rsplit_once('/').unwrap_or(("", topic));
    let ns = if ns.is_empty() { "/" } else { ns };
    Name::new(ns, base).map_err(|e| GraphError(format!("topic name {topic:?}: {e}")))
}

fn publisher<T: MessageType + Serialize>(
    node: &mut ros2_client::Node,
    topic: &str,
    qos: &QosProfile,
) -> Result<Publisher<T>, GraphError> {
    let t = node
        .create_topic(&topic_name(topic)?, type_name::<T>(), qos)
        .map_err(|e| err(topic)(e.to_string()))?;
    node.create_publisher(&t, None)
        .map_err(|e| err(topic)(e.to_string()))
}

fn subscription<T: MessageType + DeserializeOwned + 'static>(
    node: &mut ros2_client::Node,
    topic: &str,
    qos: &QosProfile,
) -> Result<Subscription<T>, GraphError> {
    let t = node
        .create_topic(&topic_name(topic)?, type_name::<T>(), qos)
        .map_err(|e| err(topic)(e.to_string()))?;
    node.create_subscription(&t, None)
        .map_err(|e| err(topic)(e.to_string()))
}

/// The graph behind its lock (a panic while it was held leaves it usable: the graph
/// holds no invariant a half-done publish breaks).
pub(crate) fn lock(
    g: &std::sync::Arc<std::sync::Mutex<Graph>>,
) -> std::sync::MutexGuard<'_, Graph> {
    g.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}
