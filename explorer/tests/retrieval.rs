//! Retrieval on a fixture: 36 items across 6 apps, 16 instructions; for every instruction
//! the right app's items rank first.

use mobileuse_explorer::store::KnowledgeStore;

const ITEMS: &[(&str, &str)] = &[
    (
        "Clock",
        "Alarms live on the Alarm tab at the bottom of the Clock app.",
    ),
    (
        "Clock",
        "The round + button on the Alarm tab adds a new alarm and opens a time picker.",
    ),
    (
        "Clock",
        "An alarm is switched on or off with the toggle at the right of its row.",
    ),
    (
        "Clock",
        "The Timer tab starts a countdown; type minutes on its keypad and press Start.",
    ),
    (
        "Clock",
        "The Stopwatch tab has Start, Lap and Reset buttons.",
    ),
    (
        "Clock",
        "Repeat days of an alarm are set by expanding the alarm row.",
    ),
    (
        "Notes",
        "New notes are created with the + button at the bottom right of the note list.",
    ),
    (
        "Notes",
        "A new note starts titled Untitled; clear the title field before typing a title.",
    ),
    (
        "Notes",
        "Save is at the top right of the note editor; Back also keeps the note.",
    ),
    ("Notes", "Long-press a note in the list to delete it."),
    (
        "Notes",
        "The search icon at the top of the list finds notes by title or body.",
    ),
    ("Notes", "The note body is the large field below the title."),
    (
        "Settings",
        "Wi-Fi is toggled under Network & internet, then Internet.",
    ),
    (
        "Settings",
        "Bluetooth has its own switch under Connected devices.",
    ),
    (
        "Settings",
        "Airplane mode is a switch on the Network & internet page.",
    ),
    ("Settings", "Brightness is a slider under Display."),
    ("Settings", "Dark theme is switched on under Display."),
    (
        "Settings",
        "The search bar at the top of Settings finds any setting by name.",
    ),
    (
        "Contacts",
        "The + button at the bottom right adds a contact; first and last name come first.",
    ),
    (
        "Contacts",
        "A contact's phone number field is below the name fields.",
    ),
    (
        "Contacts",
        "Contacts are edited with the pencil icon on the contact's page.",
    ),
    (
        "Contacts",
        "Favourites are marked with the star on a contact's page.",
    ),
    ("Contacts", "The list of people is sorted by first name."),
    (
        "Contacts",
        "Email addresses are added under the phone field of a contact.",
    ),
    (
        "Calendar",
        "New events are created with the + button; the title comes first.",
    ),
    (
        "Calendar",
        "The event start and end times are set with the time rows below the title.",
    ),
    (
        "Calendar",
        "Swipe left or right to change the month in month view.",
    ),
    (
        "Calendar",
        "The Today button jumps back to the current date.",
    ),
    (
        "Calendar",
        "An event is deleted from the menu on its detail page.",
    ),
    (
        "Calendar",
        "Meetings can repeat weekly with the Does not repeat row.",
    ),
    (
        "Calculator",
        "Digits are typed on the keypad; = shows the result in the display.",
    ),
    (
        "Calculator",
        "The x key multiplies, so 17 times 23 is typed as 17 x 23.",
    ),
    (
        "Calculator",
        "C clears the display; the backspace arrow removes one digit.",
    ),
    (
        "Calculator",
        "The square root and percent keys are on the advanced panel, swipe the keypad left.",
    ),
    ("Calculator", "Division uses the / key on the right column."),
    (
        "Calculator",
        "Results can be copied by long-pressing the display.",
    ),
];

/// (instruction, the app whose items must come first)
const CASES: &[(&str, &str)] = &[
    ("Set an alarm for 7:30 am on weekdays", "Clock"),
    ("Wake me up at 6:45 tomorrow", "Clock"),
    ("Start a 10 minute timer", "Clock"),
    ("Create a note called Groceries with milk and eggs", "Notes"),
    ("Delete the note about the meeting", "Notes"),
    ("Turn off Wi-Fi", "Settings"),
    ("Enable airplane mode", "Settings"),
    ("Make the screen brightness 80%", "Settings"),
    (
        "Add a contact named Ada Lovelace with phone 555 0100",
        "Contacts",
    ),
    ("Mark Bob as a favourite contact", "Contacts"),
    ("Schedule a meeting with Alice on Friday at 3pm", "Calendar"),
    (
        "Add an event Dentist to my calendar next Tuesday",
        "Calendar",
    ),
    ("What is 17 times 23?", "Calculator"),
    ("Calculate the square root of 144", "Calculator"),
    ("Divide 120 by 8 on the calculator", "Calculator"),
    ("Use the Stopwatch to time a lap", "Clock"),
];

#[test]
fn the_right_apps_items_rank_first_for_every_instruction() {
    let dir = std::env::temp_dir().join(format!("mobileuse-retrieval-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut store = KnowledgeStore::open(&dir.join("knowledge.sqlite")).unwrap();
    for (app, text) in ITEMS {
        store.add(app, text, Some("fixture")).unwrap();
    }
    assert_eq!(
        store.list(None).unwrap().len(),
        ITEMS.len(),
        "no fixture item merged"
    );
    assert_eq!(store.apps().unwrap().len(), 6);

    let mut failures = Vec::new();
    for (instruction, app) in CASES {
        let results = store.search(instruction, None, 5).unwrap();
        let apps: Vec<&str> = results.iter().map(|r| r.item.app.as_str()).collect();
        if results.len() < 5 || apps.iter().any(|a| a != app) {
            failures.push(format!(
                "{instruction:?}: expected {app} first, got {apps:?}"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));

    // Within the app, the best-matching item comes first.
    let top = store.search("Start a 10 minute timer", None, 1).unwrap();
    assert!(top[0].item.text.contains("Timer tab"), "{top:?}");
    let top = store.search("What is 17 times 23?", None, 1).unwrap();
    assert!(top[0].item.text.contains("multiplies"), "{top:?}");
    // An explicit app wins over what the words suggest.
    let top = store.search("add something", Some("calendar"), 3).unwrap();
    assert!(top.iter().all(|r| r.item.app == "Calendar"), "{top:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
