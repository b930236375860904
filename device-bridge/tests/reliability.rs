//! Several phones on one bridge, exactly-once by action id (and only for the sender that used
//! it first), a phone that drops mid-action, and an adb server restart.

mod common;

use std::time::{Duration, Instant};

use common::{assert_executed, center_of, within, Rig, STEP};
use mobileuse_protocol::{
    Action, ActionId, ActionOutcome, ActionRequest, ActionStatus, Device, DeviceSerial, ErrorCode,
    InstanceId, QueryError, Role, Sender, SettleOptions, SystemButton,
};

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn two_phones_one_bridge_actions_land_on_the_right_one() {
    let a = common::phone().await;
    let b = common::phone().await;
    let rig = Rig::start("twophones", &[&a, &b], |_| {}).await;
    let (sa, sb) = (a.serial(), b.serial());

    assert_executed(
        &rig.act(
            &sa,
            Action::Open {
                text: "Settings".into(),
            },
        )
        .await,
    );
    assert_executed(
        &rig.act(
            &sb,
            Action::Open {
                text: "Clock".into(),
            },
        )
        .await,
    );
    assert_eq!(a.state().foreground, "com.android.settings");
    assert_eq!(b.state().foreground, "com.android.deskclock");

    let wifi_b = b.state().settings.wifi;
    assert_executed(
        &rig.act(
            &sa,
            Action::Click {
                coordinate: center_of(&a, "switch_wifi"),
            },
        )
        .await,
    );
    assert_ne!(a.state().settings.wifi, wifi_b);
    assert_eq!(
        b.state().settings.wifi,
        wifi_b,
        "the other phone is untouched"
    );

    // Concurrent actions on both phones.
    let (oa, ob) = tokio::join!(
        rig.act(
            &sa,
            Action::SystemButton {
                button: SystemButton::Home
            }
        ),
        rig.act(
            &sb,
            Action::Open {
                text: "contacts".into()
            }
        ),
    );
    assert_executed(&oa);
    assert_executed(&ob);
    assert_eq!(a.state().foreground, "com.android.launcher3");
    assert_eq!(b.state().foreground, "com.android.contacts");
    assert_eq!(oa.frame_after.unwrap().device.as_str(), sa);
    assert_eq!(ob.frame_after.unwrap().device.as_str(), sb);
    rig.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_duplicate_action_id_runs_once() {
    let phone = common::phone().await;
    let serial = phone.serial();
    let rig = Rig::start("dup", &[&phone], |_| {}).await;
    assert_executed(
        &rig.act(
            &serial,
            Action::Open {
                text: "Settings".into(),
            },
        )
        .await,
    );
    let toggle = Action::Click {
        coordinate: center_of(&phone, "switch_wifi"),
    };
    let before = phone.state().settings.wifi;

    // Three at once with the same id, then one more later.
    let id = ActionId::random();
    let (o1, o2, o3) = tokio::join!(
        rig.act_with_id(&serial, id.clone(), toggle.clone()),
        rig.act_with_id(&serial, id.clone(), toggle.clone()),
        rig.act_with_id(&serial, id.clone(), toggle.clone()),
    );
    let o4 = rig.act_with_id(&serial, id.clone(), toggle.clone()).await;
    for o in [&o1, &o2, &o3, &o4] {
        assert_executed(o);
        assert_eq!(
            o.frame_after, o1.frame_after,
            "every reply is the first outcome"
        );
    }
    let firsts = [&o1, &o2, &o3, &o4].iter().filter(|o| !o.duplicate).count();
    assert_eq!(firsts, 1, "exactly one reply is not marked duplicate");
    assert_eq!(
        phone.state().settings.wifi,
        !before,
        "toggled once, not 4 times"
    );

    // The same id from another sender (the same session, another envelope sender) is
    // refused: not executed, and its first outcome not shown.
    let other = rig.bus.as_sender(Sender {
        role: Role::Operator,
        instance: InstanceId::new("someone-else").unwrap(),
    });
    let device = DeviceSerial::new(serial.clone()).unwrap();
    let replay = other
        .query::<ActionRequest, ActionOutcome>(
            &other.keys().act(&device),
            ActionRequest {
                action_id: id.clone(),
                action: toggle.clone(),
                settle: SettleOptions::default(),
                then_encode: None,
            },
            STEP,
        )
        .await;
    match replay {
        Err(QueryError::Service(e)) => {
            assert_eq!(e.code, ErrorCode::Forbidden, "{e}");
            assert!(e.message.contains("first used by another sender"), "{e}");
            let first = o1.frame_after.as_ref().unwrap().frame_id.to_string();
            assert!(!e.message.contains(&first), "no first outcome: {e}");
        }
        unexpected => panic!("a replay from another sender must be refused: {unexpected:?}"),
    }
    assert_eq!(phone.state().settings.wifi, !before, "not toggled again");
    assert!(
        rig.act_with_id(&serial, id.clone(), toggle.clone())
            .await
            .duplicate
    );

    // A new id toggles again.
    assert_executed(&rig.act(&serial, toggle).await);
    assert_eq!(phone.state().settings.wifi, before);
    rig.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_phone_dropped_mid_action_fails_in_time_and_comes_back() {
    let phone = common::phone().await;
    let serial = phone.serial();
    let rig = Rig::start("drop", &[&phone], |c| c.action_timeout_ms = 5_000).await;
    assert_executed(
        &rig.act(
            &serial,
            Action::Open {
                text: "Settings".into(),
            },
        )
        .await,
    );

    // The phone drops the connection on the next command it receives: the action's tap.
    phone.faults().drop_after_commands(0);
    let started = Instant::now();
    let o = rig
        .act(
            &serial,
            Action::Click {
                coordinate: center_of(&phone, "switch_wifi"),
            },
        )
        .await;
    let took = started.elapsed();
    assert!(matches!(o.status, ActionStatus::Failed { .. }), "{o:?}");
    assert!(
        took < Duration::from_millis(5_000 + 2_000 + 1_000),
        "failed within its deadline: {took:?}"
    );

    // adb connect again (the bridge keeps trying) and the phone is served again.
    // While it is away its queryables are gone too: "nothing serves" means not back yet.
    within(60, "phone back", async {
        let device = Device::new(&rig.bus, DeviceSerial::new(serial.as_str()).unwrap());
        loop {
            let home = Action::SystemButton {
                button: SystemButton::Home,
            };
            let settle = SettleOptions {
                max_ms: 2000,
                interval_ms: 60,
            };
            match device.act(ActionId::random(), home, settle).await {
                Ok(o) if o.status == ActionStatus::Executed => break,
                Ok(_) => {}
                Err(e) if e.is_transport() => {}
                Err(e) => panic!("act reply: {e}"),
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    })
    .await;
    assert_eq!(phone.state().foreground, "com.android.launcher3");
    rig.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn an_adb_server_restart_is_survived() {
    let phone = common::phone().await;
    let serial = phone.serial();
    let rig = Rig::start("restart", &[&phone], |_| {}).await;
    assert_executed(
        &rig.act(
            &serial,
            Action::Open {
                text: "Clock".into(),
            },
        )
        .await,
    );
    rig.adb.kill();
    tokio::time::sleep(Duration::from_millis(500)).await;
    rig.adb.start_again();
    within(60, "served after the restart", async {
        loop {
            let reply = rig
                .bus
                .query::<mobileuse_protocol::ActionRequest, mobileuse_protocol::ActionOutcome>(
                    &rig.bus
                        .keys()
                        .act(&mobileuse_protocol::DeviceSerial::new(serial.clone()).unwrap()),
                    mobileuse_protocol::ActionRequest {
                        action_id: ActionId::random(),
                        action: Action::Open {
                            text: "Settings".into(),
                        },
                        settle: Default::default(),
                        then_encode: None,
                    },
                    STEP,
                )
                .await;
            if matches!(reply, Ok(ref env) if env.body.status == ActionStatus::Executed) {
                break;
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    })
    .await;
    assert_eq!(phone.state().foreground, "com.android.settings");
    rig.stop().await;
}
