//! The MobileUse wire protocol: everything that crosses the bus.
//!
//! - [`ids`]: validated id newtypes that fit in one key chunk ([`TaskId`], [`DeviceSerial`], ...).
//! - [`role`]: the roles a process plays.
//! - [`messages`]: every message type of every role, and the [`Message`] trait.
//! - [`codec`]: the envelope and the only MessagePack code in the workspace.
//! - [`keys`]: one function per key expression.
//! - [`limits`]: the byte limit of every message kind (checked before decoding) and the
//!   field limits of requests.
//! - [`bus`]: shared bus flags, opening a Zenoh session, typed publish/subscribe/query/serve.
//! - [`device`]: the typed device client ([`Device`]: info, capture, frame, act).
//! - [`pool`]: worker pools over liveliness, for services that scale out.
//! - [`apps`]: the one table of well-known apps (labels, packages, aliases, keywords).
//! - [`acl`]: who may do what on the bus, the table the router's access-control list is
//!   written from; [`secure`]: the secure profile's files and the Zenoh settings they make.
//!
//! Architecture invariant: no other crate names the codec or formats a key expression.

pub mod acl;
pub mod apps;
pub mod bus;
pub mod codec;
pub mod device;
pub mod ids;
pub mod keys;
pub mod limits;
pub mod messages;
pub mod pool;
pub mod role;
pub mod samples;
pub mod secure;

pub use bus::{
    Bus, BusArgs, BusConfig, BusError, BusEvent, BusFile, Mode, QueryError, Service, Subscription,
    Watch,
};
pub use codec::{
    decode, decode_dynamic, encode, DecodeError, DynamicEnvelope, Envelope, Sender, WrongSender,
};
pub use device::{list_devices, Device, DeviceError, DeviceOp, DEVICE_QUERY_TIMEOUT};
pub use ids::{ActionId, DeviceSerial, FrameId, IdError, InstanceId, KnowledgeId, TaskId};
pub use keys::Keys;
pub use limits::LimitError;
pub use messages::*;
pub use pool::{PoolError, Served, WorkerPool};
pub use role::Role;
